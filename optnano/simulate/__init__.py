"""The closed loop in time: plants sampled exactly, the non-ideal stage, controllers, metrics.

``simulate(plant, controller, trajectory, **options)`` (contract: ``optnano simulate``) returns a
:class:`~optnano.simulate.result.SimResult` with ``.columns`` (as in sim.csv) and ``.metrics``
(schema ``optnano.sim/1``).  The package imports its compiled kernel (numba) only when used, so
that ``import optnano`` stays fast.
"""

from __future__ import annotations

from typing import Any

__all__ = ["simulate", "SCHEMA", "warm_up_in_background"]

SCHEMA = "optnano.sim/1"


def simulate(plant: Any, controller: Any, trajectory: Any, **options: Any) -> Any:
    """Simulate the loop in time; see :func:`optnano.simulate.api.simulate`."""
    from optnano.simulate.api import simulate as _simulate

    return _simulate(plant, controller, trajectory, **options)


def _warm_up() -> None:
    """Load (or compile) every compiled kernel once, on tiny inputs."""
    import numpy as np

    from optnano.simulate import csvtext, hysteresis, kernel, metrics

    hysteresis.bouc_wen_path(np.array([0.0, 1.0]), 0.3, 0.1, 0.05)
    csvtext.table_csv(["a"], np.zeros((1, 1)))
    kernel.ticks_per_second()
    z1 = np.zeros((2, 1))
    steady, moving = metrics.reference_masks(z1, z1, 1.0, 0.0)
    metrics.axis_metrics(np.zeros(2), np.zeros(2), 0, steady, moving)
    z2, zi = np.zeros((1, 1)), np.zeros(1, dtype=np.int64)
    step_m, out_c = kernel.pack_plant(np.ones((1, 1)), np.ones((1, 1)), np.zeros((1, 1)),
                                      np.ones((1, 1)))
    eff = np.zeros((1, kernel.E_COLS))
    eff[0, kernel.E_GAIN], eff[0, kernel.E_SCALE] = 1.0, 1.0
    eff[0, [kernel.E_DAC_LO, kernel.E_AMP_LO]] = -np.inf
    eff[0, [kernel.E_DAC_HI, kernel.E_AMP_HI]] = np.inf
    sens = np.zeros((1, kernel.S_COLS))
    sens[0, kernel.S_ADC_LO], sens[0, kernel.S_ADC_HI] = -np.inf, np.inf
    kernel.run_loop(step_m, out_c, z2, 1, 1, eff, sens, z2, z2,
                    np.full(1, kernel.K_ZERO, dtype=np.int64), np.zeros((1, 1, 6)), zi,
                    np.zeros((1, kernel.SMC_COLS)), np.zeros((1, 3)), np.eye(1), z2, z2, z2, 1.0,
                    z2.copy(), z2.copy(), z2.copy(), zi.copy(), zi.copy())
    from optnano.simulate import kernel_batch

    stacks = [kernel_batch.stack_plants([m]) for m in (step_m, out_c)]
    kernel_batch.run_loops(*stacks[0], *stacks[1], z2[None], np.ones(1, dtype=np.int64),
                           np.ones(1, dtype=np.int64), eff[None], sens[None], z2[None],
                           z2[None], np.zeros(1, dtype=np.int64),
                           np.full(1, kernel.K_ZERO, dtype=np.int64), np.zeros((1, 1, 6)), zi,
                           np.zeros((1, kernel.SMC_COLS)), np.zeros((1, 3)), np.eye(1), z2, z2,
                           z2, 1.0, z2[None].copy(), z2[None].copy(), z2[None].copy(),
                           zi[None].copy(), zi[None].copy(), zi.copy())
    y2 = np.zeros((2, 1))
    ring = np.zeros((3, 1))
    hyst = np.zeros((1, 2))
    stage = (np.eye(1), z2, eff, hyst, np.zeros(1), np.zeros(1), z2.copy(), zi.copy(),
             np.zeros(3), np.zeros(3), step_m, out_c, 1, 1, ring, z2, y2, sens, y2.copy(),
             y2.copy(), 1.0)
    kernel.stage_step(0, np.zeros(1), *stage)
    from optnano.simulate import kernel_slot

    kernel_slot.shortcut_stretch(0, np.zeros((3, 4)), np.zeros(4), 0, 1, 2, 0, 1, 3, 1e-9,
                                 np.zeros((3, 1)), 1, 1e-9, np.zeros(2), np.zeros(1), *stage)


def warm_up_in_background() -> Any:
    """Start loading the compiled kernels in a daemon thread (``optnano run`` does it at its
    start, so that numba's one-time start-up overlaps the identification and tuning); returns
    the thread."""
    import threading

    def quiet() -> None:
        # only a head start: a failure here shows again, with its message, in the first call
        try:
            from numba.core.errors import NumbaError

            try:
                _warm_up()
            except (NumbaError, OSError, RuntimeError, ValueError, TypeError):
                pass
        except ImportError:
            pass

    thread = threading.Thread(target=quiet, name="optnano-simulate-warm-up", daemon=True)
    thread.start()
    return thread


# ``optnano.simulate(plant, controller, trajectory)`` calls the function (the contract's call)
from optnano.callable_module import make_callable  # noqa: E402

make_callable(__name__, simulate)
