"""The docs' generated tables match the committed JSON they are made from."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from services.doc_tables import TABLE_KINDS, blocks, regenerate_pages, render, stale
from shared.errors import InvalidInput

ROOT = Path(__file__).resolve().parents[1]


def test_every_generated_table_in_the_docs_is_what_its_json_gives() -> None:
    behind = stale(ROOT)
    assert not behind, "run `samara report docs`: " + ", ".join(
        f"{b.page.relative_to(ROOT)} ({b.kind} {b.source})" for b in behind
    )


@pytest.mark.parametrize(
    ("page", "least"),
    [("docs/results.md", 7), ("docs/fidelity.md", 1), ("docs/studies/peer.md", 1)],
)
def test_the_result_pages_carry_generated_tables(page: str, least: int) -> None:
    found = blocks(ROOT / page, ROOT)
    assert len(found) >= least and {b.kind for b in found} <= set(TABLE_KINDS)


def _copy(tmp_path: Path) -> Path:
    root = tmp_path / "repo"
    shutil.copytree(ROOT / "docs", root / "docs")
    shutil.copy(ROOT / "README.md", root / "README.md")
    return root


def test_a_table_edited_by_hand_is_found_and_rebuilt(tmp_path: Path) -> None:
    root = _copy(tmp_path)
    page = root / "docs" / "results.md"
    text = page.read_text()
    assert "| −33.25 |" not in text and "| **−33.25** |" in text  # the optimised 9.2 mean
    page.write_text(text.replace("| **−33.25** |", "| **−34.25** |", 1))
    (behind,) = stale(root)
    assert behind.page == page and behind.source == "docs/results/spin-9.2.json"
    assert regenerate_pages(root) == [page] and page.read_text() == text
    assert not stale(root)


def test_a_json_that_changes_makes_its_table_stale(tmp_path: Path) -> None:
    root = _copy(tmp_path)
    report = root / "docs" / "results" / "optimizers-run.json"
    report.write_text(report.read_text().replace("-3.7075668917702163", "-3.8075668917702163"))
    (behind,) = stale(root)
    assert behind.kind == "optimizers" and "−3.808" in behind.generated


def test_the_peer_block_grows_with_the_records_of_a_new_solver_folder(tmp_path: Path) -> None:
    root = _copy(tmp_path)
    peer = root / "docs" / "data" / "peer"
    (peer / "samara-positivity").mkdir()
    shutil.copy(peer / "samara" / "seed30.json", peer / "samara-positivity" / "seed30.json")
    (behind,) = stale(root)
    assert behind.kind == "peer" and behind.source == "docs/data/peer"
    assert "samara with the positivity limiter on the same meshes:" in behind.generated
    assert "seed30 over time (samara with the positivity limiter):" in behind.generated


def test_a_peer_folder_without_public_code_records_or_with_a_stray_json_is_refused(
    tmp_path: Path,
) -> None:
    with pytest.raises(InvalidInput, match="no flight record of the public code"):
        render("peer", tmp_path, tmp_path)
    (tmp_path / "summary.json").write_text('{"seeds": []}')
    with pytest.raises(InvalidInput, match="not a flight record"):
        render("peer", tmp_path, tmp_path)


def test_an_unknown_kind_or_a_missing_file_is_refused(tmp_path: Path) -> None:
    with pytest.raises(InvalidInput, match="unknown table kind 'plot'"):
        render("plot", Path("docs/results/spin-9.2.json"), ROOT)
    with pytest.raises(InvalidInput, match="cannot read"):
        render("paper-evaluation", Path("none.json"), tmp_path)


def test_report_docs_check_exits_1_on_a_stale_table_and_0_after_the_rewrite(
    tmp_path: Path,
) -> None:
    from cli import _assemble
    from cli.apps import app

    _assemble()
    root = _copy(tmp_path)
    page = root / "docs" / "results.md"
    page.write_text(page.read_text().replace("| **−33.25** |", "| **−3.25** |", 1))
    check = ["report", "docs", "--root", str(root), "--check"]
    stale_run = CliRunner().invoke(app, check)
    assert stale_run.exit_code == 1 and "docs/results.md" in stale_run.output
    rewrite = CliRunner().invoke(app, ["report", "docs", "--root", str(root)])
    assert rewrite.exit_code == 0 and "rewritten: docs/results.md" in rewrite.output
    assert CliRunner().invoke(app, check).exit_code == 0
    missing = CliRunner().invoke(app, ["report", "docs", "--root", str(tmp_path / "no")])
    assert missing.exit_code == 2 and "no docs/ folder" in missing.output
