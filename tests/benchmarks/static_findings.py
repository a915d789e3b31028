"""The static-analysis findings of the float export, counted per tool and rule (docs/pil.md).

Prints the deviation record (:data:`runtime.export.deviations.RECORD`, counted per rule by
:func:`~runtime.export.deviations.rule_counts`; shipped in the export
as ``DEVIATIONS.md``): the total, the number of rules, the MISRA C:2012 and the clang-tidy
findings, then each rule with its count, the most frequent first. ``tests/c/
test_static_analysis.py`` runs cppcheck's MISRA addon and clang-tidy over a float export
and fails unless their findings are this record, per tool, rule, file and function.

Run: ``.venv/bin/python tests/benchmarks/static_findings.py``.
"""

from __future__ import annotations

from collections import Counter

from runtime.export.deviations import rule_counts


def main() -> None:
    per_rule = rule_counts()
    per_tool: Counter[str] = Counter()
    for (tool, _rule), n in per_rule.items():
        per_tool[tool] += n
    print(
        f"{sum(per_rule.values())} findings in {len(per_rule)} rules: "
        f"{per_tool['cppcheck']} MISRA C:2012 (cppcheck), {per_tool['clang-tidy']} clang-tidy"
    )
    for (tool, rule), n in sorted(per_rule.items(), key=lambda kv: (-kv[1], kv[0])):
        print(f"{tool}: {rule}: {n}")


if __name__ == "__main__":
    main()
