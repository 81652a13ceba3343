"""Predictive cost adaptive control (PCAC) augmentation, Sec. III.C of papers/000.

``rls`` (Eqs. 42-49), ``forgetting`` (Eqs. 50-52, F-test variable-rate
forgetting), ``bocf`` (Eqs. 53-57), ``mpc`` (Eqs. 58-61) and ``controller``
(Algorithms 1-2 wired into a Controller of the common step loop).
"""
