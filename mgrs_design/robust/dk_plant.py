"""The open-loop generalized plant of a loop with its uncertainty channels, for mu-synthesis.

:func:`uncertain_generalized_plant` closes the same interconnection as
:func:`~mgrs_design.robust.perturbed.closed_loop_lft` (the physical LFT of the loop's box and
its weights) but leaves the controller out: inputs ``[w_Delta; exogenous; u]``, outputs
``[z_Delta; performance; y]``, so that ``F_l(P, K)`` is that function's ``N_aug`` for any
controller ``K``. :func:`mu_synthesis` runs D-K iteration
(:func:`mgrs_design.hinf.dk.dk_iteration`) on it with the structure the complex-mu certificate
of ``mc`` uses (:func:`~mgrs_design.robust.loop_robustness.certify_complex`): every Delta
channel an independent complex scalar (the real repeated parameters relaxed to complex ones,
a sound over-bound), and the performance block one full complex block.
"""

from __future__ import annotations

from dataclasses import dataclass

import control as ct
import numpy as np
import scipy.linalg as sla

from mgrs_design.hinf.dk import DKResult, dk_iteration
from mgrs_design.hinf.dk_scalings import ScalingBlock
from mgrs_design.synthesis.generalized_plant import loop_blocks, signal_names
from mgrs_design.robust.lft_reduce import reduce_lft
from mgrs_design.robust.perturbed import ClosedLoopLft, lft_system, physical_lft

__all__ = ["UncertainPlant", "uncertain_generalized_plant", "mu_synthesis", "dk_controller"]


@dataclass(frozen=True)
class UncertainPlant:
    """A generalized plant with its uncertainty channels and block structure.

    Attributes
    ----------
    A, B, C, D : ndarray
        Inputs ``[w_Delta (n_delta); exogenous (n_exogenous); u (ncon)]``, outputs
        ``[z_Delta (n_delta); performance (n_performance); y (nmeas)]``.
    nmeas, ncon : int
    index : ndarray
        The box parameter of each Delta channel (the channels of a parameter whose range is
        degenerate are left out).
    blocks : tuple of ScalingBlock
        One ``1 x 1`` complex block per Delta channel, then the performance block.
    n_delta, n_exogenous, n_performance : int
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    nmeas: int
    ncon: int
    index: np.ndarray
    blocks: tuple
    n_delta: int
    n_exogenous: int
    n_performance: int


def uncertain_generalized_plant(loop: str, mission, weights, space, *, scale: float = 1.0,
                                balance: bool = True, reduce: bool = False,
                                reduce_rtol: float = 1e-12) -> UncertainPlant:
    """The loop's generalized plant over its box, controller open (module docstring).

    Parameters
    ----------
    loop : {"drag_free", "pitch", "roll_yaw"}
    mission, weights
        As for :func:`~mgrs_design.robust.perturbed.closed_loop_lft`.
    space : ParameterSpace
        The loop's box (:func:`mgrs_design.robust.uncertainty.parameter_space`).
    scale : float
        Box scaling about its centre.
    balance : bool
        Scale the states by powers of two (an exact similarity), as ``closed_loop_lft``.
    reduce : bool
        Keep only the structurally reachable and observable Delta channels
        (:func:`~mgrs_design.robust.lft_reduce.reduce_lft`, with ``[exogenous; u]`` as its
        inputs and ``[performance; y]`` as its outputs, so that ``F_l(P, K)`` is unchanged for
        every parameter value and every controller): the repetitions of the mixed-mu
        certificate's small M-Delta model, and fewer scaling filters for D-K.
    reduce_rtol : float
        Its rank tolerance.
    """
    plft = physical_lft(loop, mission, space, scale=scale)
    G = lft_system(plft)
    names = signal_names(loop)
    u, y = list(names["control"]), list(names["measurement"])
    b = loop_blocks(loop, mission, weights)
    syss = [G] + b["W_d"] + b["W_n"] + b["W_p"] + b["W_u"] + b["W_s"]
    if b["W_pdot"]:
        # the rate weights read the second derivatives of the true measurements
        yd2 = [f"{s}_true_d2" for s in y]
        syss += [ct.ss(w.A, w.B, w.C, w.D, inputs=[ni], outputs=list(w.output_labels),
                       name=w.name) for w, ni in zip(b["W_pdot"], yd2)]
    r = plft.S.size
    exo, perf = list(b["names"]["exogenous"]), list(b["names"]["performance"])
    inp = [f"wD_{i}" for i in range(r)] + exo + u
    out = [f"zD_{i}" for i in range(r)] + perf + y
    P = ct.ss(ct.interconnect(syss, inplist=inp, outlist=out, inputs=inp, outputs=out,
                              check_unused=False))
    A, B, C, D = (np.asarray(getattr(P, m), dtype=float) for m in "ABCD")
    # a parameter with a degenerate range (e.g. a noise scale pinned at 1) carries nothing:
    # its channels are left out (they would only add scaling states)
    index = plft.S.index.copy()
    keep = plft.coords.half[index] > 0
    cols = np.concatenate([np.flatnonzero(keep), np.arange(r, B.shape[1])])
    rows = np.concatenate([np.flatnonzero(keep), np.arange(r, C.shape[0])])
    B, C, D = B[:, cols], C[rows], D[np.ix_(rows, cols)]
    index, r = index[keep], int(keep.sum())
    if balance and A.size:
        _, (t, _) = sla.matrix_balance(A, permute=False, separate=True)
        A, B, C = A * t[None, :] / t[:, None], B / t[:, None], C * t[None, :]
    if reduce and r:
        full = ClosedLoopLft(A, B, C, D, index, r, len(exo) + len(u), len(perf) + len(y),
                             plft.coords)
        red = reduce_lft(full, rtol=reduce_rtol)
        A, B, C, D, index, r = red.A, red.B, red.C, red.D, np.asarray(red.index), red.n_delta
    blocks = tuple([ScalingBlock("full", 1)] * r
                   + [ScalingBlock("full", len(exo), len(perf))])
    return UncertainPlant(A, B, C, D, len(y), len(u), index, blocks, r, len(exo), len(perf))


def mu_synthesis(plant: UncertainPlant, *, frequencies, initial_controller=None,
                 **options) -> DKResult:
    """D-K iteration on an :class:`UncertainPlant` (keywords of
    :func:`mgrs_design.hinf.dk.dk_iteration`); ``initial_controller`` e.g. the loop's current
    design, so that iteration 0 is its robustness analysis."""
    return dk_iteration(plant.A, plant.B, plant.C, plant.D, plant.nmeas, plant.ncon,
                        plant.blocks, frequencies=frequencies,
                        initial_controller=initial_controller, **options)


def dk_controller(loop: str, mission, weights, space, *, initial_controller=None,
                  frequencies=None) -> DKResult:
    """The D-K controller of ``loop`` as its weight file's ``[synthesis]`` table asks.

    The D-K iteration of ``[synthesis] method = "dk"`` on its own (the design command's path,
    with certification, reduction and export, is
    :func:`mgrs_design.robust.dk_design.synthesize_dk`): the uncertain generalized plant of the
    loop's box with the small M-Delta model's repetitions (:func:`uncertain_generalized_plant`,
    ``reduce=True``), D-K iteration with the table's
    ``max_iter``, ``max_order`` and ``mu_rtol`` (``weights.synthesis``), from
    ``initial_controller`` when given (e.g. the loop's H-infinity design). The controller's
    inputs and outputs are the loop's measurements and controls, as the H-infinity design's,
    so it closes the design plant ``P`` the same way (reduction, certification and export
    apply unchanged; its closed-loop ``||N||inf`` is that of ``F_l(P, K)``, not ``gamma``).

    Parameters
    ----------
    frequencies : array_like, optional
        Analysis grid, rad/s (default: 20 points per decade over the plant's dynamics).
    """
    opts = {}
    syn = getattr(weights, "synthesis", None)
    if syn is not None:
        opts = {"max_iter": syn.max_iter, "max_order": syn.max_order, "mu_rtol": syn.mu_rtol}
    plant = uncertain_generalized_plant(loop, mission, weights, space, reduce=True)
    return mu_synthesis(plant, frequencies=frequencies, initial_controller=initial_controller,
                        **opts)
