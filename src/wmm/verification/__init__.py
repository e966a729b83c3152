"""The paper checked: its matrices as printed and corrected, a SymPy derivation, ``wmm check``.

- :mod:`wmm.verification.paper`: S, J, M, V_m, G, B of the paper, printed (typos reproduced)
  and corrected, and the list of errata;
- :mod:`wmm.verification.symbolic`: the Lagrangian model derived with SymPy (optional);
- :mod:`wmm.verification.check`: ``wmm check``, Pinocchio against both, per matrix.

May import any lower layer; uses :mod:`wmm.scenario`, :mod:`wmm.model` (docs/architecture.md).
"""
