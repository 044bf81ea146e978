"""The numba kernel (private): imported only by :mod:`chatter_gym.sim.batch`.

layout (array columns and limits) <- field (vector field) <- steps (plain RK4) <- events,
stretch (stretched sub-steps at events) <- fast (plain-step fast paths) <- driver (run_batch).
"""
