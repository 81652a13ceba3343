"""Aerial push-and-slide (papers/001, Peric et al.): a tilt-rotor hexacopter pressing a
force-sensing ball end effector on a whiteboard and sliding along it.

Modules: ``parameters`` (every platform number, with sources), ``model_builder``
(generates ``models/aerial_hexacopter.xml``), ``allocation`` (static
allocation, pseudo-inverse, per-arm tilt/thrust), ``friction`` (bristle
stick-slip model), ``reference`` (pose + force trajectory), ``metrics``,
``env`` (the Gymnasium env ``interaction_bench/AerialPushSlide-v0``) and
``bench``.
"""
