"""The deviation record of the exported library: each static-analysis finding, why safe.

``cppcheck --addon=misra`` (MISRA C:2012) and ``clang-tidy`` (bugprone-*, cert-*,
clang-analyzer-*) over ``fsmc_controller.c`` / ``.h`` and the model's CasADi C of
the default export (model ``paper``, scenario ``line-circle``) report the findings
of :data:`RECORD`: tool, rule, file, function and count. :data:`WHY` says, per
rule, why each is safe. The export ships both as ``DEVIATIONS.md``
(:func:`deviations_markdown`); ``tests/c/test_static_analysis.py`` runs the tools
and compares their findings with the record, so a new finding fails the tests
until it is fixed or recorded here with its reason. ``{casadi}`` stands for the
model's CasADi file (``fsmc_<model>_casadi``).
"""

from __future__ import annotations

from collections import Counter

from runtime.base.markup import Code, Heading, Paragraph, Table, to_markdown

#: Rule -> why its findings are safe here.
WHY: dict[str, str] = {
    "MISRA C:2012 2.2": "CasADi's work-size queries write `0*sizeof(...)` for empty work "
    "arrays: an expression with no effect on the result, generated for uniformity.",
    "MISRA C:2012 2.3": "`fsmc_real_matches_casadi_real` is a compile-time assertion (an "
    "array of size -1 if `fsmc_real` and `casadi_real` differ); it is meant to be unused.",
    "MISRA C:2012 2.5": "`FSMC_REAL_IS_FLOAT` and the rule base's size macros (e.g. "
    "`FSMC_N_KEEP`, the levels `[fuzzy] truncate` keeps per input) are public API for the "
    "integrator's code; the library itself need not use them.",
    "MISRA C:2012 8.4": "CasADi's introspection functions (`_n_in`, `_name_in`, "
    "`_sparsity_in`, `_work`, ...) are declared in the generated header, which the generated "
    "C does not include; header and C come from the same Function, so the declarations "
    "match. Link with `-Wl,--gc-sections` to drop the unused ones.",
    "MISRA C:2012 8.9": "A read-only CasADi sparsity table (`static const`) at file scope "
    "used by one function: no mutable state.",
    "MISRA C:2012 10.3": "0/1 flags: an int flag set from a comparison (`compensated = "
    "variant != FSMC_VARIANT_SMC`), and CasADi's `a=(x<=y)` stored in a real; the values "
    "are exactly 0 or 1 in either type.",
    "MISRA C:2012 10.4": "CasADi's `5*sizeof(...)`: a small int constant times size_t, no "
    "overflow and no sign issue.",
    "MISRA C:2012 11.9": "`0` as the null pointer constant (`res[4] = 0`, CasADi's "
    "`if (res[1]!=0)`): C99 defines it as such, the same as NULL.",
    "MISRA C:2012 12.1": "Operands of arithmetic and relational operators rely on C's "
    "precedence (`a && b <= c`, `x*y + z`); the order of evaluation of every sum is "
    "fixed by the template and tested bit for bit against the Python runtime.",
    "MISRA C:2012 12.3": "The addon counts the commas of declarations with several "
    "declarators (`int q, p, j;`, struct members `fsmc_real l, psi;`); no comma operator "
    "is used.",
    "MISRA C:2012 14.4": "int 0/1 flags as conditions (`if (compensated)`; the library is "
    "C99 without `<stdbool.h>` types in its API) and CasADi's pointer tests "
    "(`if (sz_arg)`): well defined.",
    "MISRA C:2012 15.5": "Early returns: each check of `fsmc_init` / `fsmc_step` returns "
    "its code before anything is written (the documented error contract, tested for every "
    "code); CasADi's `switch` returns per case.",
    "MISRA C:2012 16.6": "CasADi's `switch (i)` over the inputs of a one-input function has "
    "one case and a default; the default handles every other index.",
    "MISRA C:2012 17.7": "`memset`'s return value is its first argument: nothing to check.",
    "MISRA C:2012 18.4": "`leader + 3`, `follower + 3`: the velocity half of a "
    "`FSMC_STATE_SIZE` (6) state array, inside the array; `rule + FSMC_N_BLOCK`: "
    "`fsmc_step`'s rule pass steps through `Theta` one block of rules at a time, "
    "`FSMC_N_HEAD` steps, never past its end (GCC vectorises this form).",
    "MISRA C:2012 20.10": "CasADi's `CASADI_PREFIX(ID)` pastes the export's prefix onto "
    "identifiers (`##`); the expansion is fixed, no argument has side effects.",
    "bugprone-branch-clone": "CasADi's `switch` returning the same sparsity pattern for "
    "inputs of the same shape: identical branches by construction.",
    "bugprone-easily-swappable-parameters": "The API's `fsmc_step(c, leader, follower, "
    "desired, u)` and CasADi's `(arg, res, iw, w)`: fixed, documented signatures; the "
    "self-test and the closed-loop tests would catch a swapped call.",
    "bugprone-implicit-widening-of-multiplication-result": "`theta[k * FSMC_N_LEVELS]`-"
    "style offsets: int products below FSMC_N_RULES * 2 (1250), far from overflow.",
    "bugprone-narrowing-conversions": "CasADi's `a=(x<=y)` stores a comparison (0 or 1, "
    "int) in a real: exact.",
}

#: (tool, rule, file, function, count) of every finding of the default export.
RECORD: tuple[tuple[str, str, str, str, int], ...] = (
    ("clang-tidy", "bugprone-branch-clone", "{casadi}.c", "{casadi}_G_inv_sparsity_in", 1),
    ("clang-tidy", "bugprone-branch-clone", "{casadi}.c", "{casadi}_nominal_d_sparsity_in", 1),
    ("clang-tidy", "bugprone-branch-clone", "{casadi}.c", "{casadi}_relative_state_sparsity_in", 1),
    (
        "clang-tidy",
        "bugprone-branch-clone",
        "{casadi}.c",
        "{casadi}_relative_state_sparsity_out",
        1,
    ),
    ("clang-tidy", "bugprone-easily-swappable-parameters", "fsmc_controller.c", "(file scope)", 3),
    ("clang-tidy", "bugprone-easily-swappable-parameters", "{casadi}.c", "{casadi}_G_inv_work", 1),
    (
        "clang-tidy",
        "bugprone-easily-swappable-parameters",
        "{casadi}.c",
        "{casadi}_G_inv_work_bytes",
        1,
    ),
    (
        "clang-tidy",
        "bugprone-easily-swappable-parameters",
        "{casadi}.c",
        "{casadi}_casadi_version",
        1,
    ),
    (
        "clang-tidy",
        "bugprone-easily-swappable-parameters",
        "{casadi}.c",
        "{casadi}_nominal_d_work",
        1,
    ),
    (
        "clang-tidy",
        "bugprone-easily-swappable-parameters",
        "{casadi}.c",
        "{casadi}_nominal_d_work_bytes",
        1,
    ),
    (
        "clang-tidy",
        "bugprone-easily-swappable-parameters",
        "{casadi}.c",
        "{casadi}_relative_state_work",
        1,
    ),
    (
        "clang-tidy",
        "bugprone-easily-swappable-parameters",
        "{casadi}.c",
        "{casadi}_relative_state_work_bytes",
        1,
    ),
    (
        "clang-tidy",
        "bugprone-implicit-widening-of-multiplication-result",
        "fsmc_controller.c",
        "fsmc_step",
        5,
    ),
    ("clang-tidy", "bugprone-narrowing-conversions", "{casadi}.c", "casadi_f0", 4),
    ("cppcheck", "MISRA C:2012 10.3", "fsmc_controller.c", "fsmc_spacing", 3),
    ("cppcheck", "MISRA C:2012 10.3", "fsmc_controller.c", "fsmc_step", 4),
    ("cppcheck", "MISRA C:2012 10.3", "{casadi}.c", "casadi_f0", 8),
    ("cppcheck", "MISRA C:2012 10.4", "{casadi}.c", "{casadi}_G_inv_work_bytes", 1),
    ("cppcheck", "MISRA C:2012 10.4", "{casadi}.c", "{casadi}_nominal_d_work_bytes", 1),
    ("cppcheck", "MISRA C:2012 10.4", "{casadi}.c", "{casadi}_relative_state_work_bytes", 2),
    ("cppcheck", "MISRA C:2012 11.9", "fsmc_controller.c", "fsmc_relative_state", 1),
    ("cppcheck", "MISRA C:2012 11.9", "{casadi}.c", "casadi_f0", 5),
    ("cppcheck", "MISRA C:2012 11.9", "{casadi}.c", "casadi_f1", 4),
    ("cppcheck", "MISRA C:2012 11.9", "{casadi}.c", "casadi_f2", 2),
    ("cppcheck", "MISRA C:2012 12.1", "fsmc_controller.c", "fsmc_basis", 8),
    ("cppcheck", "MISRA C:2012 12.1", "fsmc_controller.c", "fsmc_config_ok", 3),
    ("cppcheck", "MISRA C:2012 12.1", "fsmc_controller.c", "fsmc_fis_psi", 1),
    ("cppcheck", "MISRA C:2012 12.1", "fsmc_controller.c", "fsmc_g_inv", 4),
    ("cppcheck", "MISRA C:2012 12.1", "fsmc_controller.c", "fsmc_init", 5),
    ("cppcheck", "MISRA C:2012 12.1", "fsmc_controller.c", "fsmc_nominal_d", 4),
    ("cppcheck", "MISRA C:2012 12.1", "fsmc_controller.c", "fsmc_positive", 1),
    ("cppcheck", "MISRA C:2012 12.1", "fsmc_controller.c", "fsmc_project", 1),
    ("cppcheck", "MISRA C:2012 12.1", "fsmc_controller.c", "fsmc_relative_state", 4),
    ("cppcheck", "MISRA C:2012 12.1", "fsmc_controller.c", "fsmc_set_theta", 3),
    ("cppcheck", "MISRA C:2012 12.1", "fsmc_controller.c", "fsmc_step", 24),
    ("cppcheck", "MISRA C:2012 12.1", "fsmc_controller.c", "fsmc_theta_max", 1),
    ("cppcheck", "MISRA C:2012 12.3", "fsmc_controller.c", "fsmc_basis", 2),
    ("cppcheck", "MISRA C:2012 12.3", "fsmc_controller.c", "fsmc_config_normal", 1),
    ("cppcheck", "MISRA C:2012 12.3", "fsmc_controller.c", "fsmc_config_ok", 1),
    ("cppcheck", "MISRA C:2012 12.3", "fsmc_controller.c", "fsmc_copy_config", 1),
    ("cppcheck", "MISRA C:2012 12.3", "fsmc_controller.c", "fsmc_default_config", 1),
    ("cppcheck", "MISRA C:2012 12.3", "fsmc_controller.c", "fsmc_init", 1),
    ("cppcheck", "MISRA C:2012 12.3", "fsmc_controller.c", "fsmc_project", 1),
    ("cppcheck", "MISRA C:2012 12.3", "fsmc_controller.c", "fsmc_set_theta", 1),
    ("cppcheck", "MISRA C:2012 12.3", "fsmc_controller.c", "fsmc_step", 6),
    ("cppcheck", "MISRA C:2012 12.3", "fsmc_controller.h", "(file scope)", 1),
    ("cppcheck", "MISRA C:2012 12.3", "{casadi}.c", "casadi_f0", 2),
    ("cppcheck", "MISRA C:2012 12.3", "{casadi}.c", "casadi_f1", 1),
    ("cppcheck", "MISRA C:2012 12.3", "{casadi}.c", "casadi_f2", 4),
    ("cppcheck", "MISRA C:2012 14.4", "fsmc_controller.c", "fsmc_step", 5),
    ("cppcheck", "MISRA C:2012 14.4", "{casadi}.c", "{casadi}_G_inv_work", 4),
    ("cppcheck", "MISRA C:2012 14.4", "{casadi}.c", "{casadi}_nominal_d_work", 4),
    ("cppcheck", "MISRA C:2012 14.4", "{casadi}.c", "{casadi}_relative_state_work", 4),
    ("cppcheck", "MISRA C:2012 15.5", "fsmc_controller.c", "fsmc_basis", 1),
    ("cppcheck", "MISRA C:2012 15.5", "fsmc_controller.c", "fsmc_config_normal", 3),
    ("cppcheck", "MISRA C:2012 15.5", "fsmc_controller.c", "fsmc_config_ok", 5),
    ("cppcheck", "MISRA C:2012 15.5", "fsmc_controller.c", "fsmc_default_config", 1),
    ("cppcheck", "MISRA C:2012 15.5", "fsmc_controller.c", "fsmc_fis_psi", 1),
    ("cppcheck", "MISRA C:2012 15.5", "fsmc_controller.c", "fsmc_init", 6),
    ("cppcheck", "MISRA C:2012 15.5", "fsmc_controller.c", "fsmc_set_theta", 4),
    ("cppcheck", "MISRA C:2012 15.5", "fsmc_controller.c", "fsmc_step", 15),
    ("cppcheck", "MISRA C:2012 15.5", "fsmc_controller.c", "fsmc_strerror", 10),
    ("cppcheck", "MISRA C:2012 15.5", "{casadi}.c", "{casadi}_G_inv_default_in", 1),
    ("cppcheck", "MISRA C:2012 15.5", "{casadi}.c", "{casadi}_G_inv_name_in", 6),
    ("cppcheck", "MISRA C:2012 15.5", "{casadi}.c", "{casadi}_G_inv_name_out", 2),
    ("cppcheck", "MISRA C:2012 15.5", "{casadi}.c", "{casadi}_G_inv_sparsity_in", 6),
    ("cppcheck", "MISRA C:2012 15.5", "{casadi}.c", "{casadi}_G_inv_sparsity_out", 2),
    ("cppcheck", "MISRA C:2012 15.5", "{casadi}.c", "{casadi}_nominal_d_default_in", 1),
    ("cppcheck", "MISRA C:2012 15.5", "{casadi}.c", "{casadi}_nominal_d_name_in", 7),
    ("cppcheck", "MISRA C:2012 15.5", "{casadi}.c", "{casadi}_nominal_d_name_out", 2),
    ("cppcheck", "MISRA C:2012 15.5", "{casadi}.c", "{casadi}_nominal_d_sparsity_in", 7),
    ("cppcheck", "MISRA C:2012 15.5", "{casadi}.c", "{casadi}_nominal_d_sparsity_out", 2),
    ("cppcheck", "MISRA C:2012 15.5", "{casadi}.c", "{casadi}_relative_state_default_in", 1),
    ("cppcheck", "MISRA C:2012 15.5", "{casadi}.c", "{casadi}_relative_state_name_in", 6),
    ("cppcheck", "MISRA C:2012 15.5", "{casadi}.c", "{casadi}_relative_state_name_out", 6),
    ("cppcheck", "MISRA C:2012 15.5", "{casadi}.c", "{casadi}_relative_state_sparsity_in", 6),
    ("cppcheck", "MISRA C:2012 15.5", "{casadi}.c", "{casadi}_relative_state_sparsity_out", 6),
    ("cppcheck", "MISRA C:2012 16.6", "{casadi}.c", "{casadi}_G_inv_default_in", 1),
    ("cppcheck", "MISRA C:2012 16.6", "{casadi}.c", "{casadi}_nominal_d_default_in", 1),
    ("cppcheck", "MISRA C:2012 16.6", "{casadi}.c", "{casadi}_relative_state_default_in", 1),
    ("cppcheck", "MISRA C:2012 17.7", "fsmc_controller.c", "fsmc_init", 1),
    ("cppcheck", "MISRA C:2012 18.4", "fsmc_controller.c", "fsmc_g_inv", 2),
    ("cppcheck", "MISRA C:2012 18.4", "fsmc_controller.c", "fsmc_nominal_d", 2),
    ("cppcheck", "MISRA C:2012 18.4", "fsmc_controller.c", "fsmc_relative_state", 2),
    ("cppcheck", "MISRA C:2012 18.4", "fsmc_controller.c", "fsmc_step", 1),
    ("cppcheck", "MISRA C:2012 2.2", "{casadi}.c", "{casadi}_G_inv_work_bytes", 3),
    ("cppcheck", "MISRA C:2012 2.2", "{casadi}.c", "{casadi}_nominal_d_work_bytes", 3),
    ("cppcheck", "MISRA C:2012 2.2", "{casadi}.c", "{casadi}_relative_state_work_bytes", 2),
    ("cppcheck", "MISRA C:2012 2.3", "fsmc_controller.c", "(file scope)", 1),
    ("cppcheck", "MISRA C:2012 2.5", "fsmc_controller.h", "(file scope)", 2),
    ("cppcheck", "MISRA C:2012 20.10", "{casadi}.c", "(file scope)", 2),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "casadi_sq", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_G_inv", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_G_inv_checkout", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_G_inv_decref", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_G_inv_default_in", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_G_inv_incref", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_G_inv_n_in", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_G_inv_n_out", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_G_inv_name_in", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_G_inv_name_out", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_G_inv_release", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_G_inv_sparsity_in", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_G_inv_sparsity_out", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_G_inv_work", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_G_inv_work_bytes", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_casadi_int_size", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_casadi_real_size", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_casadi_version", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_nominal_d", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_nominal_d_checkout", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_nominal_d_decref", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_nominal_d_default_in", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_nominal_d_incref", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_nominal_d_n_in", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_nominal_d_n_out", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_nominal_d_name_in", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_nominal_d_name_out", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_nominal_d_release", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_nominal_d_sparsity_in", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_nominal_d_sparsity_out", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_nominal_d_work", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_nominal_d_work_bytes", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_relative_state", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_relative_state_checkout", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_relative_state_decref", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_relative_state_default_in", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_relative_state_incref", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_relative_state_n_in", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_relative_state_n_out", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_relative_state_name_in", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_relative_state_name_out", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_relative_state_release", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_relative_state_sparsity_in", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_relative_state_sparsity_out", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_relative_state_work", 1),
    ("cppcheck", "MISRA C:2012 8.4", "{casadi}.c", "{casadi}_relative_state_work_bytes", 1),
    ("cppcheck", "MISRA C:2012 8.9", "{casadi}.c", "(file scope)", 1),
)


def record_counter(casadi_base: str) -> Counter[tuple[str, str, str, str]]:
    """:data:`RECORD` for an export whose CasADi file is ``casadi_base`` (.c)."""
    out: Counter[tuple[str, str, str, str]] = Counter()
    for tool, rule, file, function, n in RECORD:
        key = (tool, rule, file.format(casadi=casadi_base), function.format(casadi=casadi_base))
        out[key] += n
    return out


def rule_counts() -> Counter[tuple[str, str]]:
    """The findings of :data:`RECORD` per ``(tool, rule)``."""
    out: Counter[tuple[str, str]] = Counter()
    for tool, rule, _file, _function, n in RECORD:
        out[(tool, rule)] += n
    return out


def deviations_markdown(casadi_base: str) -> str:
    """``DEVIATIONS.md``: the rules, their counts and reasons, then every location."""
    per_rule = rule_counts()
    rules = sorted(per_rule.items(), key=lambda kv: rule_order(*kv[0]))
    locations = [
        (tool, rule, Code(file.format(casadi=casadi_base)),
         Code(function.format(casadi=casadi_base)), str(n))
        for tool, rule, file, function, n in RECORD
    ]  # fmt: skip
    return to_markdown(
        [
            Heading("Static-analysis deviations of the library", 1),
            Paragraph(
                "`cppcheck --addon=misra --std=c99` (MISRA C:2012) and `clang-tidy "
                "-checks=-*,bugprone-*,cert-*,clang-analyzer-*` over `fsmc_controller.c` (with "
                f"`fsmc_controller.h`) and `{casadi_base}.c`. Every finding is listed; the "
                "project's tests run both tools and compare. "
                f"{sum(per_rule.values())} findings in {len(per_rule)} rules; no cert-* or "
                "clang-analyzer-* finding."
            ),
            Table(
                ("tool", "rule", "findings", "why it is safe"),
                tuple((tool, rule, str(n), WHY[rule]) for (tool, rule), n in rules),
            ),
            Heading("Locations"),
            Table(("tool", "rule", "file", "function", "findings"), tuple(locations)),
        ]
    )


def rule_order(tool: str, rule: str) -> tuple:
    """Sort key: by tool, then MISRA rules by number (2.2 before 10.3), others by name."""
    if rule.startswith("MISRA"):
        number = rule.rsplit(" ", 1)[-1].split(".")
        return (tool, tuple(int(p) for p in number if p.isdigit()), "")
    return (tool, (), rule)
