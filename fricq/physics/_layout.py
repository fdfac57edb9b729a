"""The simulator kernel's array layouts, importable without numba.

A copy of the constants of :mod:`fricq.physics._kernels` that :mod:`fricq.physics.simulate`
needs before it calls a kernel: importing ``_kernels`` imports numba (about a second), which
the ahead-of-time compiled path (:mod:`fricq._aot`) avoids. They are copied, not imported by
``_kernels``, because numba's on-disk cache of a kernel is keyed by its own file alone: a
constant changed in another file would leave stale compiled code. tests/physics/test_aot.py
checks that every value here equals the one in ``_kernels``.
"""

from __future__ import annotations

# Friction model codes (order of fricq.rig.FRICTION_MODELS).
COULOMB, COULOMB_STATIC, STRIBECK, KARNOPP, LUGRE = 0, 1, 2, 3, 4
N_FRICTION_PARAMS = 10
# Mechanics vector layout.
R_M, R_MROD, R_L, R_J, R_G, R_BETA, R_PIV_B, R_PIV_C = range(8)
# Sensor vector layout.
S_XRES, S_THRES, S_VEL_HZ = range(3)
# Input modes.
MODE_CLOSED, MODE_OPEN, MODE_RAMP = 0, 1, 2
# Ramp vector layout: rate [A/s], travel [m], rest [s], max current [A], first direction.
RAMP_RATE, RAMP_TRAVEL, RAMP_REST, RAMP_IMAX, RAMP_DIR0 = range(5)
# Output channels of the simulator kernel, per controller tick.
(OUT_I, OUT_X, OUT_TH, OUT_XD, OUT_THD, OUT_XT, OUT_THT, OUT_VT, OUT_OMT, OUT_F, OUT_UC,
 OUT_UF) = range(12)
N_OUT = 12
# Simulator state vector layout: plant, observer, ramp state machine, tick counter.
(ST_X, ST_TH, ST_V, ST_OM, ST_Z, ST_VHAT, ST_OMHAT, ST_XPREV, ST_THPREV, ST_RDIR, ST_RPHASE,
 ST_RT0, ST_RX0, ST_TICK) = range(14)
N_STATE = 14
