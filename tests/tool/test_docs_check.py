"""``make docs-check`` (tests/docs_check.py): the numbers of docs/ and README.md are the
numbers their commands print; a changed number fails, naming the doc, the line, the
number expected and the number printed."""

from __future__ import annotations

import os
import shutil
import subprocess

import pytest

from runtime.base.paths import REPO_ROOT
from tests import docs_check
from tests.docs_check import (
    BlockError,
    blocks_of,
    check,
    markdown_files,
    numbers_of,
    stray_problems,
    strays_of,
)

DOC = """# Notes

Outside any block: 42 and eq. (7) are not checked.

<!-- docs-check: printf 'rms 0.01844 m, share 62.5 %%, peak 1.2e-3, x86-64\\n' -->
The RMS is 0.018 m in 62.5 % of the periods, peak 1.2e-3 (`--duration 40` is code).
<!-- /docs-check -->

<!-- docs-check tol=0.05 slow: printf '100.0\\n' -->
About 104 s.
<!-- /docs-check -->
"""


def test_numbers_are_read_as_the_module_says() -> None:
    text = "x86-64 ra-smc l-psi -0.5 1.2e-3 57 % (`--dt 1e-3`) <!-- 9 --> 0.018."
    assert [n.text for n in numbers_of(text)] == ["-0.5", "1.2e-3", "57", "0.018"]


def test_a_doc_that_matches_passes_and_a_changed_number_fails(tmp_path) -> None:
    doc = tmp_path / "notes.md"
    doc.write_text(DOC)
    blocks = blocks_of(doc)
    assert [(b.line, b.slow, b.tol, len(b.numbers)) for b in blocks] == [
        (5, False, 1e-6, 3),
        (9, True, 0.05, 1),
    ]
    assert check([doc], slow=True, quiet=True) == (2, [])
    doc.write_text(DOC.replace("0.018 m", "0.019 m").replace("About 104", "About 106"))
    ran, problems = check([doc], slow=True, quiet=True)
    assert ran == 2 and len(problems) == 2, problems
    assert f"{doc}:6: expected 0.019 (the doc), printed 0.01844 nearest" in problems[0]
    assert f"{doc}:10: expected 106 (the doc), printed 100 nearest" in problems[1]
    assert check([doc], slow=False, quiet=True)[0] == 1  # the slow block skipped


def test_a_failing_command_and_malformed_blocks_are_named(tmp_path) -> None:
    doc = tmp_path / "bad.md"
    doc.write_text("<!-- docs-check: exit 3 -->\n1\n<!-- /docs-check -->\n")
    ran, problems = check([doc], slow=False, quiet=True)
    assert ran == 1 and "the command failed (exit 3)" in problems[0]
    for text, why in (
        ("<!-- docs-check: true -->\n1\n", "no closing"),
        ("<!-- docs-check fast: true -->\n<!-- /docs-check -->\n", "unknown option"),
        ("<!-- /docs-check -->\n", "without an opening"),
    ):
        doc.write_text(text)
        with pytest.raises(BlockError, match=why):
            blocks_of(doc)
    assert docs_check.main([str(doc)]) == 2


def test_a_block_runs_outside_the_repository_and_may_not_write_in_it(tmp_path) -> None:
    """A block's relative ``--out results/...`` lands in its scratch folder, where the
    repository's entries resolve; a block that writes in the repository anyway fails.
    The repository is a stand-in (a git repository of two tracked files): a write in the
    real one would fail the checks the other test workers run meanwhile."""
    repo = tmp_path / "repo"
    (repo / "docs").mkdir(parents=True)
    (repo / "pyproject.toml").write_text("[project]\n")
    (repo / "docs" / "ARCHITECTURE.md").write_text("# map\n")
    git = ["git", "-c", "user.name=t", "-c", "user.email=t@t"]
    subprocess.run([*git, "init", "-q"], cwd=repo, check=True, timeout=60)
    subprocess.run([*git, "add", "."], cwd=repo, check=True, timeout=60)
    probe = repo / "docs" / "docs-check-probe.txt"
    doc = tmp_path / "writes.md"
    doc.write_text(
        "<!-- docs-check: mkdir -p results/x && echo 1 > results/x/a && test -f pyproject.toml"
        ' && test -f docs/ARCHITECTURE.md && test "$(pwd -P)" != '
        f"{repo.resolve()} && cat results/x/a -->\n1\n<!-- /docs-check -->\n"
        f"<!-- docs-check: echo 2 > {probe}; echo 2 -->\n2\n<!-- /docs-check -->\n"
    )
    listing = sorted(os.listdir(repo))
    ran, problems = check([doc], slow=False, quiet=True, root=repo)
    assert ran == 2 and len(problems) == 1, problems
    assert f"it wrote in the repository: docs/{probe.name}; write under /tmp" in problems[0]
    assert sorted(os.listdir(repo)) == listing  # no results/ at the root


def test_files_run_side_by_side_and_an_alone_command_with_nothing_beside(tmp_path) -> None:
    """With ``jobs=2`` the commands of two files run at once (each waits, with a deadline,
    for the other to have started, and prints 1 only then), and the ``alone`` command runs
    after both ended (it prints how many are still running: 0, and how many started: 2),
    once for the two blocks that name it; ``save`` keeps each command's output."""
    t = tmp_path / "marks"
    t.mkdir()

    def peer(me: str, other: str) -> str:
        return (
            f"touch {t}/{me}.started {t}/{me}.running; "
            f"for i in $(seq 200); do test -e {t}/{other}.started && break; sleep 0.05; done; "
            f"rm {t}/{me}.running; test -e {t}/{other}.started && echo 1"
        )

    (tmp_path / "a.md").write_text(
        f"<!-- docs-check: {peer('a', 'b')} -->\n1\n<!-- /docs-check -->\n"
    )
    (tmp_path / "b.md").write_text(
        f"<!-- docs-check: {peer('b', 'a')} -->\n1\n<!-- /docs-check -->\n"
    )
    count = f"ls {t} | grep -c running; ls {t} | grep -c started"
    (tmp_path / "c.md").write_text(
        f"<!-- docs-check alone: {count} -->\n0 and 2\n<!-- /docs-check -->\n"
        f"<!-- docs-check: {count} -->\n0 and 2\n<!-- /docs-check -->\n"
    )
    files = [tmp_path / n for n in ("c.md", "a.md", "b.md")]
    assert [b.alone for b in blocks_of(files[0])] == [True, False]
    saved = tmp_path / "saved"
    saved.mkdir()
    assert check(files, slow=False, quiet=True, jobs=2, save=saved) == (4, [])
    assert sorted(p.name for p in saved.iterdir()) == ["a-1.txt", "b-1.txt", "c-1.txt"]
    assert (saved / "c-1.txt").read_text().startswith(f"$ {count}\n# exit 0\n# stdout\n0\n2\n")
    for mark in t.iterdir():
        mark.unlink()
    ran, problems = check(files[1:], slow=False, quiet=True, jobs=1)  # one after the other
    assert ran == 2 and len(problems) == 1 and "a.md:1: the command failed" in problems[0], problems
    with pytest.raises(SystemExit) as exit_:
        docs_check.main(["--jobs", "0", str(files[0])])
    assert exit_.value.code == 2


def _docs_with_fast_blocks() -> list:
    docs = markdown_files(list(docs_check.DEFAULT_FILES))
    return [d for d in docs if any(not b.slow for b in blocks_of(d))]


def test_the_docs_hold_fast_blocks() -> None:
    assert len(_docs_with_fast_blocks()) >= 2


# One test per doc, so that the test workers share them; each runs its doc's blocks in a
# scratch folder of its own (check), and none writes in the repository.
@pytest.mark.timeout(900)
@pytest.mark.parametrize(
    "doc", _docs_with_fast_blocks(), ids=lambda d: d.relative_to(REPO_ROOT).as_posix()
)
def test_the_fast_blocks_of_the_docs_hold(doc) -> None:
    ran, problems = check([doc], slow=False, quiet=True)
    assert ran >= 1 and problems == []


@pytest.mark.timeout(300)
def test_a_deliberately_changed_number_of_a_shipped_doc_fails(tmp_path) -> None:
    doc = tmp_path / "kinematic.md"
    shutil.copy(REPO_ROOT / "docs" / "kinematic.md", doc)
    text = doc.read_text(encoding="utf-8")
    assert "| 62.5 % | 0.020 | 0.018 |" in text
    doc.write_text(text.replace("| 62.5 % | 0.020 | 0.018 |", "| 62.5 % | 0.020 | 0.028 |"))
    ran, problems = check([doc], slow=False, quiet=True)
    assert ran >= 1 and len(problems) == 1 and "expected 0.028 (the doc)" in problems[0]


@pytest.mark.slow
@pytest.mark.timeout(7200)
def test_the_slow_blocks_of_the_docs_hold() -> None:
    ran, problems = check(markdown_files(list(docs_check.DEFAULT_FILES)), slow=True, quiet=True)
    assert problems == []


STRAYS = """# 3. Results

Eq. (4)–(6), Fig. 5-12, §4.1, Remark 4, follower 3, robots 2 and 3, order 1, ref. [11],
Python 3.11, QEMU 7.2, 2026-12-23 at 15:10, a 1 ms period over 20 s, exits 2, 95 %:
none of these is a result. `--duration 40` is code.

    formation simulate line-circle --duration 5

<!-- docs-inputs: the gains the example sets -->
The example sets kappa = 15 and eta = 0.5.
<!-- /docs-inputs -->

<!-- docs-check: printf '0.018\\n' -->
RMS 0.018 m.
<!-- /docs-check -->

The RMS is 0.018 m and the run takes 8.7 s.
"""


def test_the_rule_exempts_labels_code_and_inputs_and_reports_the_results(tmp_path) -> None:
    assert [n.text for n in strays_of(STRAYS)] == ["0.018", "8.7"]
    doc = tmp_path / "results.md"
    doc.write_text(STRAYS)
    problems, listing = stray_problems([doc])
    assert len(listing) == 2 and listing[0].endswith("The RMS is 0.018 m and the run takes 8.7 s.")
    assert len(problems) == 1
    assert "2 number(s) outside any docs-check block (the first: 0.018)" in problems[0]
    doc.write_text(STRAYS.replace("0.018 m and the run takes 8.7 s", "as the block says"))
    assert stray_problems([doc])[0] == []
    assert docs_check.main(["--strays", str(doc)]) == 0
    doc.write_text("<!-- docs-inputs: gains -->\nkappa = 15\n")  # never closed
    assert "1 docs-inputs region(s) opened, 0 closed" in stray_problems([doc])[0][0]
    doc.write_text("<!-- docs-inputs -->\nkappa = 15\n<!-- /docs-inputs -->\n")  # no reason
    assert "with its reason" in stray_problems([doc])[0][0]


def test_a_range_of_a_ranges_block_is_one_number() -> None:
    doc = next(iter(numbers_of("142 - 155 us and 1.9–2.0", ranges=True)))
    assert (doc.value, doc.high) == (142.0, 155.0)
    assert docs_check.matches(doc, 150.0, 0.0) and not docs_check.matches(doc, 160.0, 0.0)
    assert docs_check.matches(doc, 160.0, 0.5)
    assert [n.text for n in numbers_of("142 - 155 us")] == ["142", "155"]


def test_no_doc_holds_a_number_outside_blocks() -> None:
    """The tree's docs follow the rule: a number outside a block fails here."""
    problems, listing = stray_problems(markdown_files(list(docs_check.DEFAULT_FILES)))
    assert problems == [] and listing == []


def test_a_marker_inside_a_code_block_is_an_example_not_a_block(tmp_path) -> None:
    doc = tmp_path / "rule.md"
    doc.write_text(
        "The form:\n\n    <!-- docs-check [tol=REL]: CMD -->\n    ...\n\n"
        "```\n<!-- /docs-check -->\n```\n"
    )
    assert blocks_of(doc) == []
