"""Controllers of the spacecraft sampling task (papers/000)."""
