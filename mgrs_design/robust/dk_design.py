"""A loop's synthesis method, and mu-synthesis designs through the design pipeline.

A weight file's ``[synthesis]`` table chooses how its controller is made (``docs/weights.md``):
``method = "hinf"`` (or no table) the certified H-infinity design of
:func:`mgrs_design.synthesis.design.synthesize`, ``method = "dk"`` mu-synthesis by D-K
iteration (:func:`synthesize_dk`). :func:`synthesize_loop` dispatches on it;
:func:`design_loops` and :func:`rebuild_failures` are those of
:mod:`mgrs_design.synthesis.design` with it as their synthesizer, so ``mgrs-design design``
and ``check --rebuild`` make every loop as its weight file asks.

Why this module sits in ``robust/``: the D-K plant is the loop's generalized plant over its
uncertainty box (the physical LFT of :mod:`~mgrs_design.robust.perturbed`, the ``[uncertainty]``
table of :mod:`~mgrs_design.robust.uncertainty`), which sits above the design pipeline in the
import layers. The pipeline takes the synthesizer as an argument and the engine as a callable,
so it knows nothing of ``robust/``, and no contract changes.

A D-K design (:func:`synthesize_dk`):

1. the H-infinity design of the loop's weights on the design plant (the K step of iteration 0);
2. D-K iteration (:func:`mgrs_design.hinf.dk.dk_iteration`) from it on the uncertain plant
   with the repetitions of the small M-Delta model
   (:func:`~mgrs_design.robust.dk_plant.uncertain_generalized_plant` with ``reduce=True``),
   every Delta channel a complex scalar with its own scaling and the performance block one
   full complex block (the structure of the complex-mu bound; the mixed-mu certificate of
   ``mc`` judges the result with the real structure), the table's ``max_iter``,
   ``max_order`` and ``mu_rtol``: the controller of the iteration with the smallest peak mu;
3. that controller closed with the design plant, its stability and ``||F_l(P, K)||inf``
   certified, reduced by the ``[reduction]`` rule and re-certified, exactly as an H-infinity
   design (the engine's claimed level is the certified norm of the full-order D-K loop);
4. ``metrics.mu_synthesis``: :meth:`~mgrs_design.hinf.dk.DKResult.record` (per iteration the
   scaled norm, the peak mu upper bound and where, the scaling orders, the controller order;
   ``converged`` and ``stop_reason``) with the structure, the channel count, the grid, and
   the peak mu of the exported (reduced) controller on the same grid and bound.

Everything is deterministic: the same inputs on one machine give the same bytes.
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable

from mgrs_design.hinf.dk import DKConvergenceWarning, DKResult
from mgrs_design.shaping.weights import SynthesisMethod
from mgrs_design.synthesis import design as pipeline

__all__ = ["STRUCTURE", "MuSynthesisEngineResult", "synthesize_loop", "synthesize_dk",
           "design_loops", "rebuild_failures"]

STRUCTURE = ("complex: one complex scalar per Delta channel (repeated real parameters relaxed), "
             "the performance block one full complex block")
"""The uncertainty structure the D step scales for (stored in ``metrics.mu_synthesis``)."""


@dataclass(frozen=True)
class MuSynthesisEngineResult:
    """What the D-K engine hands the design pipeline (the fields it reads of an H-infinity
    result, and the iteration).

    Attributes
    ----------
    K : control.StateSpace
        The D-K controller, ``u = K y``.
    gamma : float
        Its certified ``||F_l(P, K)||inf`` on the design plant (the level the pipeline checks
        its own recomputation against).
    dk : DKResult
    initial : object
        The H-infinity result of iteration 0.
    """

    K: Any
    gamma: float
    dk: DKResult
    initial: Any


def synthesize_loop(inputs, **options):
    """The design of ``inputs`` by its weight file's ``[synthesis] method``.

    Parameters
    ----------
    inputs : mgrs_design.synthesis.design.DesignInputs
    **options
        Passed to :func:`mgrs_design.synthesis.design.synthesize` or :func:`synthesize_dk`.

    Returns
    -------
    mgrs_design.synthesis.design.DesignResult
    """
    spec = inputs.weights.synthesis
    if spec is not None and spec.method == "dk":
        return synthesize_dk(inputs, **options)
    return pipeline.synthesize(inputs, **options)


def _exported_mu(plant, K, frequencies) -> tuple[float, float]:
    """Peak grid mu bound (and where, rad/s) of ``F_l(plant, K)``: iteration 0 of
    :func:`~mgrs_design.hinf.dk.dk_iteration` from ``K`` with no K step after it."""
    import control as ct

    from mgrs_design.linsys import as_arrays
    from mgrs_design.robust.dk_plant import mu_synthesis

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DKConvergenceWarning)      # max_iter=0: analysis only
        r = mu_synthesis(plant, frequencies=frequencies, max_iter=0,
                         initial_controller=as_arrays(ct.ss(K), name="K"))
    return float(r.iterations[0].peak_mu), float(r.iterations[0].peak_frequency)


def synthesize_dk(inputs, *, frequencies=None, hinfnorm: Callable | None = None,
                  **hinf_options):
    """The mu-synthesis design of one loop (module docstring, steps 1-4).

    Parameters
    ----------
    inputs : mgrs_design.synthesis.design.DesignInputs
        Its weights' ``[synthesis]`` table gives ``max_iter``, ``max_order``, ``mu_rtol``
        (without a table, the defaults of :class:`~mgrs_design.shaping.weights.SynthesisMethod`).
    frequencies : array_like, optional
        The D-K analysis grid, rad/s (default: 20 points per decade over the uncertain
        plant's dynamics, :func:`mgrs_design.linsys.frequency_grid`).
    hinfnorm : callable, optional
        The norm that certifies the closed loops (default :func:`mgrs_design.hinf.hinfnorm`).
    **hinf_options
        Keywords of :func:`mgrs_design.hinf.hinfsyn` for the H-infinity design of iteration 0.

    Returns
    -------
    mgrs_design.synthesis.design.DesignResult
        ``metrics.mu_synthesis`` holds the iteration's record; ``synthesis`` the
        :class:`MuSynthesisEngineResult`.

    Raises
    ------
    InputError
        A malformed ``[uncertainty]`` table of the mission file.
    AssumptionError, ConvergenceError, CertificationError
        From the H-infinity design of iteration 0 or the certification of the D-K loop.
    """
    import control as ct

    from mgrs_design import hinf
    from mgrs_design.inputs.project import MISSION_FILE
    from mgrs_design.linsys import as_arrays
    # the uncertain plant needs the CasADi attitude model: imported for a D-K design only, so
    # that H-infinity designs run without CasADi
    from mgrs_design.robust.dk_plant import mu_synthesis, uncertain_generalized_plant
    from mgrs_design.robust.uncertainty import load_uncertainty, parameter_space

    hinfnorm = hinfnorm or hinf.hinfnorm
    # the table's bounds (its defaults without a table, when called from Python)
    spec, loop = inputs.weights.synthesis or SynthesisMethod("dk"), inputs.loop
    space = parameter_space(loop, inputs.mission, load_uncertainty(inputs.root / MISSION_FILE))
    plant = uncertain_generalized_plant(loop, inputs.mission, inputs.weights, space,
                                        reduce=True)

    def engine(Pp, **options) -> MuSynthesisEngineResult:
        first = hinf.hinfsyn(Pp, **options)
        with warnings.catch_warnings():
            # not converging is recorded (converged, stop_reason) and printed by the command
            warnings.simplefilter("ignore", DKConvergenceWarning)
            dk = mu_synthesis(plant, frequencies=frequencies,
                              initial_controller=as_arrays(first.K, name="K"),
                              max_iter=spec.max_iter, max_order=spec.max_order,
                              mu_rtol=spec.mu_rtol)
        K = ct.ss(dk.Ak, dk.Bk, dk.Ck, dk.Dk)
        gamma = float(hinfnorm(Pp.to_statespace().lft(K, Pp.n_control, Pp.n_measurement))[0])
        return MuSynthesisEngineResult(K, gamma, dk, first)

    result = pipeline.synthesize(inputs, hinfsyn=engine, hinfnorm=hinfnorm, **hinf_options)
    dk = result.synthesis.dk
    mu, where = _exported_mu(plant, result.K, dk.frequencies)
    record = {**dk.record(), "structure": STRUCTURE, "channels": int(plant.n_delta),
              "grid_points": int(dk.frequencies.size),
              "grid_rad_s": [float(dk.frequencies[0]), float(dk.frequencies[-1])],
              "exported_peak_mu": mu, "exported_peak_frequency_rad_s": where}
    return dataclasses.replace(result, metrics={**result.metrics, "mu_synthesis": record})


def design_loops(loops: Iterable[str], root: str | Path = ".", **options):
    """:func:`mgrs_design.synthesis.design.design_loops` with each loop made as its weight file
    asks (:func:`synthesize_loop`)."""
    return pipeline.design_loops(loops, root, synthesizer=synthesize_loop, **options)


def rebuild_failures(root: str | Path, loops: Iterable[str]) -> list[str]:
    """:func:`mgrs_design.synthesis.design.rebuild_failures` with each loop re-made as its
    weight file asks (``check --rebuild``)."""
    return pipeline.rebuild_failures(root, loops, synthesizer=synthesize_loop)
