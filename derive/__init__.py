"""formation-smc's derivation: the paper's formation dynamics, re-derived with SymPy.

From a model file (the modelling assumptions as data: the l-psi scheme of eq. 4-6 or
l-l, inputs of order 2 as in eq. 3 or 1 as in eq. 1, the castor offset, the uncertainty
terms), :mod:`derive` derives eq. (7), d²T/dt² = G u_k + L u_i + F + P, proves it,
analyses Remark 4 (det G, G^{-1}), audits the terms the paper prints, and writes
``generated/<model>/``: the CasADi Functions the runtime loads, their C, a report.

The Python API is :mod:`derive.api` (``from derive import api as dv``; docs/api.md, each
function with a runnable example):
:func:`load_model`, :func:`model_names`, :func:`with_assumptions` (a model with an
assumption changed), :func:`derive_model`, :func:`check_model` (``formation check``),
:func:`generate_model` (``formation generate``), :func:`check_generated`. This package's
own module is empty, so importing one module of the package does not import the rest. The
simulation side is :mod:`runtime`'s API.
"""
