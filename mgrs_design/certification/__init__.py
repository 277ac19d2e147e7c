"""Certification of a design: the gate every committed design passes.

:mod:`.gate` verifies the discrete loop of a design and runs the whole gate on one design
file, :mod:`.independent_norm` recomputes H-infinity norms by methods independent of the
synthesis engine, :mod:`.figures` recomputes every figure a design stores from its matrices
and inputs, :mod:`.mu_gate` re-verifies each committed design's mixed-mu certificate from its
file (the "mu certificate" and "robust performance" gates of ``check``), and
:mod:`.equivalence` decides when two designs are the same design (the rule
``check --rebuild`` and ``design`` apply). It sits on the analysis, the margins, the
H-infinity norm and the artifacts; :mod:`mgrs_design.synthesis.design` runs it before writing,
``check`` on the committed set.
"""
