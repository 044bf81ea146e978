r"""``orbit(method="compiled")``: shooting for symmetric orbits in one numba call over the kernel's
single-loop runner, and the numba pieces the Python shooting shares with it.

* :mod:`.orbit`: the method's Python face (starts, levels, result), for the relay and every
  :math:`\rho` (unlocked levels) and for :math:`|\sigma|^{1/2}` (phase-locked levels, extrapolated);
* :mod:`.shooting`: the runs on the kernel (the one importer of ``sim._kernel`` outside ``sim``), the
  residuals, forward-difference Jacobians and Broyden's quasi-Newton, and the unlocked levels;
* :mod:`.phase_lock`: the phase-locked levels; :mod:`.extrapolation`: Richardson's table;
* :mod:`.section`, :mod:`.quantities`, :mod:`.floquet`: the section crossing, the quantities a level
  converges and the Floquet multipliers, shared with the Python shooting.

The numba modules import no Python shooting, simulator API or harmonic balance, so that editing those
does not recompile them (``chatter_gym.numba_cache``). This package imports nothing on its own.
"""
