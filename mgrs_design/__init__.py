"""mgrs-design: drag-free and attitude H-infinity control synthesis for MGRS.

The public API on one page, in the order data flows. Names are resolved lazily (PEP 562): importing
one layer (the simulator, which must never load the synthesis code) does not import the others.

Mission and inputs          ``load_mission``, ``Mission``
Plants (eq. 15, 21, 25)     ``drag_free_plant``, ``drag_free_matrices``, ``pitch_plant``,
                            ``roll_yaw_plant``, ``attitude_matrices``, ``thruster_lag``,
                            ``pade_delay``, ``skew``; CasADi cross-check
                            ``translational_jacobian``, ``attitude_jacobian``
Thrusters (App. 11.2)       ``load_geometry``, ``configuration_matrix``, ``row_l1_norms``,
                            ``smallest_t_max``, ``feasibility_report``, ``optimize_layout``,
                            ``load_thruster_config``, ``Allocator``, ``AllocationResult``
Weights (Sec. 6.2, 6.3)     ``load_weights``, ``Weight``, ``LoopWeights``
Generalized plants          ``generalized_plant``, ``drag_free_generalized_plant``,
(eq. 22, 28)                ``pitch_generalized_plant``, ``roll_yaw_generalized_plant``,
                            ``generalized_plant_discrete``
H-infinity engine           ``hinfsyn``, ``HinfResult``, ``hinfnorm``, ``is_stable``, ``lft``
Loop analysis               ``loop_metrics``, ``sensitivities``, ``sigma``, ``s_bandwidth_hz``,
                            ``t_bandwidth_hz``, ``disturbance_lower_bound_hz``, ``rate_transfer``
Designs                     ``load_inputs``, ``design_loops``, ``DesignResult``
Discretization (Sec. 7)     ``tustin``, ``zoh``, ``add_output_delay``, ``balanced_realization``,
                            ``verify_discrete_loop``
Artifacts and C export      ``read_design``, ``write_design``, ``Design``, ``inputs_sha256``,
                            ``stale_inputs``, ``write_header``, ``verify_header``,
                            ``build_shared_library``, ``CController``
Robustness                  ``box_from_mission``, ``draw_samples``, ``family_from_design``,
                            ``evaluate``, ``worst_case_search``, ``quadratic_stability``,
                            ``certify_fraction``
Validation simulator        ``simulate``, ``SimOptions``, ``SimResult``, ``run_from_artifacts``,
                            ``welch_asd``
Project folders             ``find_root``, ``Project`` (``mgrs-design init DIR`` writes one)
Tuning loop (notebooks)     ``load_project``, ``TuningProject``, ``TunedDesign``, ``WeightSpec``,
                            ``weight``, ``makeweight``, ``compare``, ``Comparison``,
                            ``register_figure``; on a given axis ``plot_sigma``, ``plot_weights``
Errors                      ``MgrsError``, ``InputError``, ``AssumptionError``,
                            ``ConvergenceError``, ``CertificationError``, ``ArtifactError``

Conventions: SI units; lower LFT with u = K y and N = F_l(P, K) (the paper's K_df is -K).
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

_API = {
    "errors": ["MgrsError", "InputError", "AssumptionError", "ConvergenceError",
               "CertificationError", "ArtifactError"],
    "mission": ["Mission", "load_mission"],
    "models": ["drag_free_plant", "drag_free_matrices", "pitch_plant", "roll_yaw_plant",
               "attitude_matrices", "thruster_lag", "pade_delay", "skew"],
    "models.nonlinear": ["translational_jacobian", "attitude_jacobian"],
    "thrusters": ["load_geometry", "configuration_matrix", "row_l1_norms", "smallest_t_max",
                  "feasibility_report", "optimize_layout", "load_thruster_config", "Allocator",
                  "AllocationResult"],
    "shaping": ["load_weights", "Weight", "LoopWeights"],
    "interconnect": ["generalized_plant", "drag_free_generalized_plant",
                     "pitch_generalized_plant", "roll_yaw_generalized_plant",
                     "generalized_plant_discrete"],
    "hinf": ["hinfsyn", "HinfResult", "hinfnorm", "is_stable", "lft"],
    "analysis": ["loop_metrics", "sensitivities", "sigma", "s_bandwidth_hz", "t_bandwidth_hz",
                 "disturbance_lower_bound_hz", "rate_transfer"],
    "design": ["load_inputs", "design_loops", "DesignResult"],
    "discretize": ["tustin", "zoh", "add_output_delay", "balanced_realization",
                   "verify_discrete_loop"],
    "artifact": ["read_design", "write_design", "Design", "inputs_sha256", "stale_inputs",
                 "write_header", "verify_header", "build_shared_library", "CController"],
    "robust": ["box_from_mission", "draw_samples", "family_from_design", "evaluate",
               "worst_case_search", "quadratic_stability", "certify_fraction"],
    "sim": ["simulate", "SimOptions", "SimResult", "run_from_artifacts", "welch_asd"],
    "project": ["Project", "find_root"],
    "tuning": ["load_project", "TuningProject", "TunedDesign", "WeightSpec", "weight",
               "makeweight", "compare", "Comparison", "register_figure"],
    "tuning_plots": ["plot_sigma", "plot_weights"],
}
_WHERE = {name: module for module, names in _API.items() for name in names}

__all__ = ["__version__", *_WHERE]


def __getattr__(name: str):
    try:
        module = _WHERE[name]
    except KeyError:
        raise AttributeError(f"module 'mgrs_design' has no attribute {name!r}") from None
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(__all__)
