"""Spacecraft sampling task (papers/000): env, contact laws, options, metrics."""
