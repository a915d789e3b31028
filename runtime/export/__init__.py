"""Embedded C export of the complete follower controller (paper eq. 11-21).

``formation export-c`` writes a self-contained C99 library for one model of
``generated/<model>/``: the leader-relative state (eq. 4-6), ``G^{-1}`` (eq. 7) and the
nominal ``d_0 = L u_i + F`` of eq. (8) (``ra-smc-ff``, from the leader's input
``leader_input`` of ``fsmc_step``) as CasADi-generated C, and the controller of
:mod:`runtime.control.sliding_mode` and
:mod:`runtime.control.fuzzy` rendered from
``templates/fsmc/`` and ``templates/export_c/``:

- fuzzy basis ``xi`` (eq. 11-12): the per-input max-shifted softmax of the
  Gaussian exponents, and the Kronecker product ``head`` of all but the last
  per-input vector, first input slowest, as loops over fixed-size arrays.
  ``xi = kron(head, n_4)`` itself is never formed: only ``K^3`` partial
  products are stored, on the stack;
- ``d_hat = Theta^T xi`` (eq. 13) as ``d_hat_q = sum_j n_4[j] sum_k head[k]
  Theta[k K + j][q]``, the FIS's psi input moved onto the branch around ``psi^d``
  (``psi_input``), the sliding surface (eq. 16, psi error wrapped to ``(-pi, pi]``), the
  law (eq. 20) with ``sign`` or ``sat``, ``d_0`` added for ``ra-smc-ff``;
- the adaptive law (eq. 21), forward Euler: ``u_n`` with ``Theta_n``, then
  ``Theta_{n+1}[k K + j][q] = Theta_n[k K + j][q] + head[k] (n_4[j] (T s_q / Gamma_q))``.

Every sum runs in ascending index, in the order of the runtime's CasADi step
(:func:`runtime.control.sliding_mode.controller_step_function`), so the double build
computes the Python backend's numbers bit for bit (the C simulation backend,
:mod:`runtime.sim.csim`, runs this very controller); the golden vectors are that
step's numbers (tested to 1e-9 in double, to the documented tolerance in float).

One module per concept:

- :mod:`~runtime.ccode.reals`: the two real types, their strict flags and
  tolerances; :func:`~runtime.ccode.c_polish.check_float_only`, the float-only check;
- :mod:`~runtime.fsmc.codes`: the error contract: the return codes of ``fsmc_init`` /
  ``fsmc_step``, the order of their checks, the codes of the C backend's loop;
- :mod:`~runtime.fsmc.model`: ``relative_state``, ``G_inv`` (eq. 4-7) and
  ``nominal_d`` (eq. 8), loaded and checked, and their CasADi C;
- :mod:`~runtime.fsmc.defaults`: what ``fsmc_default_config`` returns;
- :mod:`~runtime.export.reference`: ``fsmc_step`` in Python (:func:`fsmc_reference_step`);
- :mod:`~runtime.export.golden`: the golden vectors and where their inputs
  come from;
- :mod:`~runtime.export.replay`: the text I/O of ``fsmc_replay``;
- :mod:`~runtime.fsmc.struct_sizes`: the ``sizeof`` of the public structs;
- :mod:`~runtime.export.render`: the files, from ``templates/fsmc/`` and ``templates/export_c/``;
- :mod:`~runtime.export.export`: :func:`export_c`, writing them into a folder;
- :mod:`~runtime.export.build`: the export's Makefile, the Cortex-M4F flags,
  section sizes.
"""

from runtime.base.errors import FormationError
from runtime.ccode.c_polish import check_float_only
from runtime.ccode.compiler import CompileError
from runtime.ccode.reals import REALS, TOLERANCE, strict_flags
from runtime.export.build import CORTEX_M4_CFLAGS, CORTEX_M4_LDFLAGS, make, section_sizes
from runtime.export.export import ExportResult, export_c
from runtime.export.golden import (
    GOLDEN_SOURCE,
    Golden,
    GoldenInputs,
    closed_loop_inputs,
    golden_vectors,
    open_loop_inputs,
)
from runtime.export.reference import StepResult, fsmc_reference_step
from runtime.export.render import export_files
from runtime.export.replay import parse_replay, replay_text
from runtime.fsmc.codes import CODE, CODES, STEP_CHECKS
from runtime.fsmc.defaults import ControllerDefaults, controller_defaults
from runtime.fsmc.model import ControllerModel, load_controller_model, model_c_sources
from runtime.fsmc.struct_sizes import struct_sizes

__all__ = [
    "CODE",
    "CODES",
    "CORTEX_M4_CFLAGS",
    "CORTEX_M4_LDFLAGS",
    "GOLDEN_SOURCE",
    "REALS",
    "TOLERANCE",
    "CompileError",
    "ControllerDefaults",
    "ControllerModel",
    "ExportResult",
    "FormationError",
    "Golden",
    "GoldenInputs",
    "STEP_CHECKS",
    "StepResult",
    "check_float_only",
    "closed_loop_inputs",
    "controller_defaults",
    "export_c",
    "export_files",
    "fsmc_reference_step",
    "golden_vectors",
    "load_controller_model",
    "make",
    "model_c_sources",
    "open_loop_inputs",
    "parse_replay",
    "replay_text",
    "section_sizes",
    "strict_flags",
    "struct_sizes",
]
