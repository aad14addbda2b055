"""Integer codes of the dissipative contact laws, shared by the kernels and :mod:`sim.dissipation` (a leaf:
``import sim`` reads them without loading numba)."""

LAW_NONE = 0         # drag only (or nothing): elastic Hertz contacts
LAW_DASHPOT = 1      # beta d^1.5 + c d'
LAW_KK = 2           # beta (d^1.5 + 3/2 A d^0.5 d')
LAW_HC = 3           # beta d^1.5 (1 + 3/2 alpha d')
LAW_POWER = 4        # beta d^1.5 + gamma |d'|^p sign(d')
LAW_HYSTERETIC = 5   # beta d^1.5 (1 - (1 - eps) [unloading])
