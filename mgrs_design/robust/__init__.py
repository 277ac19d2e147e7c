"""Robustness of every loop over its uncertainty model: the engine ``mgrs-design mc`` runs.

* :mod:`.uncertainty`: the models of what varies: ``"mission"`` (the ``[uncertainty]`` table of
  the mission file, every loop) and ``"paper"`` (the Sec. 6.2 box of the drag-free loop:
  omega, omega_dot and K from ``[monte_carlo]``, everything else at its design value);
* :mod:`.parameter_lft`: LFT algebra of repeated real scalars (the M-Delta form of parameters);
* :mod:`.perturbed`: the perturbed plants, directly and as an LFT, closed with the design;
* :mod:`.sample_engine`: the work shared by every sample, the certified H-infinity level, the
  peak refinement and the disk margin of a sample;
* :mod:`.loop_mc`: the per-sample metrics, the worst-case search and the summary of a loop;
* :mod:`.loop_robustness`: the loop model, the delay margin and the mu certificate over the box;
* :mod:`.mu`: structured singular value bounds;
* :mod:`.executors`: fixed-size chunks run in-process, on local processes or on Dask;
* :mod:`.run`: one robustness run of a project (:func:`robustness_run`), its pass/fail rules and
  the certificate;
* :mod:`.design_certificate`: the committed certificate of each design,
  ``designs/<loop>.certificate.npz`` (:func:`certify_designs`, what ``mgrs-design certify``
  runs);
* the per-loop figure is drawn by :mod:`mgrs_design.plots.robustness`.

Names are imported lazily (:mod:`mgrs_design._lazy`) so that ``import mgrs_design.robust``
stays cheap.
"""

from __future__ import annotations

from mgrs_design._lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "uncertainty": ["load_uncertainty", "parameter_space", "model_space", "MODELS"],
    "perturbed": ["closed_loop_lft", "physical_lft", "perturbed_closed_loop"],
    "loop_mc": ["LoopMc", "Requirements", "SampleMetrics", "evaluate_samples",
                "worst_case_search", "summarize_loop"],
    "loop_robustness": ["certify_complex", "robust_gain_complex"],
    "executors": ["map_chunks"],
    "run": ["robustness_run", "RobustnessRun", "LoopRun", "build_loop_mc"],
    "design_certificate": ["certify_designs"],
}, globals())
