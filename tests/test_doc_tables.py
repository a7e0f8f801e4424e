"""The docs' generated tables match the committed JSON they are made from."""

from __future__ import annotations

import json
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
    [
        ("docs/results.md", 7),
        ("docs/fidelity.md", 1),
        ("docs/studies/peer.md", 1),
        ("docs/studies/mass-models.md", 3),
    ],
)
def test_the_result_pages_carry_generated_tables(page: str, least: int) -> None:
    found = blocks(ROOT / page, ROOT)
    assert len(found) >= least and {b.kind for b in found} <= set(TABLE_KINDS)


def _copy(tmp_path: Path) -> Path:
    root = tmp_path / "repo"
    shutil.copytree(ROOT / "docs", root / "docs")
    shutil.copytree(ROOT / "examples" / "paper", root / "examples" / "paper")
    shutil.copy(ROOT / "README.md", root / "README.md")
    return root


def _overview_rows(root: Path) -> dict[str, list[str]]:
    table = render("paper-overview", root / "docs" / "results" / "overview.json", root)
    rows = [line.strip("|").split(" | ") for line in table.splitlines()[2:]]
    return {cells[0].strip(): [c.strip() for c in cells[1:]] for cells in rows}


def test_the_overview_lists_every_experiment_with_its_budget_and_verdict(tmp_path: Path) -> None:
    from services.paper.experiments import EXPERIMENTS

    rows = _overview_rows(ROOT)
    sections = {title.split()[0] for title in rows}
    assert sections == {e.section for e in EXPERIMENTS.values()}
    assert rows["9.4 boomerang"][1:4] == ["not yet run", "–", "–"]
    # the budget is the study's own against its task file's and the protocol's
    index = json.loads((ROOT / "docs" / "results" / "overview.json").read_text())
    (first,) = index["experiments"][0]["studies"]
    recorded = json.loads((ROOT / first["path"]).read_text())
    expected = (
        f"{recorded['iterations']} of 100 iterations, {recorded['reflights']} of 12 re-flights"
    )
    assert rows["9.1 descent"][1] == expected
    assert rows["9.1 descent"][2] == "reproduction"
    # a study that ends with the paired comparison shows its verdict (here make run's study,
    # which has one, entered in the index as a second 9.1 study)
    root = _copy(tmp_path)
    index = root / "docs" / "results" / "overview.json"
    data = json.loads(index.read_text())
    study = json.loads((ROOT / "docs" / "results" / "make-run-natural.json").read_text())
    study.update(experiment="descent", task="paper-descent", column="samara")
    (root / "docs" / "results" / "new.json").write_text(json.dumps(study))
    data["experiments"][0]["studies"].append({"path": "docs/results/new.json", "anchor": "x"})
    index.write_text(json.dumps(data))
    row = _overview_rows(root)["9.1 descent"]
    c = study["comparison"]

    def percent(x: float) -> str:
        return f"{100 * x:+.1f} %".replace("-", "−")

    low, high = (percent(x) for x in c["ci95"])
    verdict = f"**{c['verdict']}**, {percent(c['relative_change'])} (95 %: {low} to {high})"
    assert row[2] == "reproduction, samara"
    assert row[3].endswith(f"; samara: {verdict}")
    assert "[samara](#x)" in row[4]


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


def test_the_peer_block_grows_with_a_solver_folders_new_record(tmp_path: Path) -> None:
    root = _copy(tmp_path)
    peer = root / "docs" / "data" / "peer"
    (peer / "samara-positivity").mkdir(exist_ok=True)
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


def test_a_paired_change_is_signed_in_the_comparison_table(tmp_path: Path) -> None:
    study = json.loads((ROOT / "docs" / "results" / "make-run-natural.json").read_text())
    c = study["comparison"]
    c.update(relative_change=0.042, ci95=[-0.0004, 0.081])
    (tmp_path / "study.json").write_text(json.dumps(study))
    best_base = render("paper-comparison", Path("study.json"), tmp_path).splitlines()[2]
    assert "| +4.2 % | 0.0 % to +8.1 % |" in best_base


def test_an_overview_naming_a_missing_study_is_refused_with_its_path(tmp_path: Path) -> None:
    (tmp_path / "task.yaml").write_text("optimizer: {iterations: 10}\n")
    entry = {"title": "9.1", "task_file": "task.yaml", "studies": [{"path": "gone.json"}]}
    (tmp_path / "index.json").write_text(json.dumps({"experiments": [entry]}))
    with pytest.raises(InvalidInput, match=r"gone\.json"):
        render("paper-overview", Path("index.json"), tmp_path)
    (tmp_path / "gone.json").write_text("{")
    with pytest.raises(InvalidInput, match=r"cannot read .*index\.json: .*gone\.json"):
        render("paper-overview", Path("index.json"), tmp_path)


def test_the_vein_sweep_signs_the_spin_marks_autorotation_and_dashes_a_diverged_flight(
    tmp_path: Path,
) -> None:
    flown = {"edge": "+x", "vein_fraction": 0.3, "grid": 41, "steps": 10_000}
    sweep = {
        "flights": [
            {
                **flown,
                "mean_omega_z_rad_s": -13.46,
                "spin_rate": 13.5,
                "spin_sign_held": True,
                "descent_speed": 1.71,
                "tilt_deg": 61.6,
                "autorotates": True,
            },
            {**flown, "edge": "-x", "diverged": "lattice Mach 0.41 at step 5600"},
        ]
    }
    (tmp_path / "vein.json").write_text(json.dumps(sweep))
    rows = render("vein-sweep", Path("vein.json"), tmp_path).splitlines()[2:]
    assert rows[0] == "| +x | 0.30 | 41³, 10,000 steps | −13.5 | 13.5 | yes | 1.71 | 62 | **yes** |"
    assert rows[1].startswith(
        "| -x | 0.30 | 41³, 10,000 steps | lattice Mach 0.41 at step 5600 | – |"
    )
    assert rows[1].endswith("| no |")


def test_the_divergence_sweep_sets_each_seeds_mass_models_side_by_side_and_counts_them(
    tmp_path: Path,
) -> None:
    flew = {"outcome": "flew", "steps": 10_000, "pattern": "steady descent"}
    sweep = {
        "flights": [
            {**flew, "seed": "seed00", "mass_model": "shell", "max_mach": 0.081,
             "descent": 1.63, "spin": 0.5, "autorotates": False},
            {**flew, "seed": "seed60", "mass_model": "shell", "max_mach": 0.09,
             "descent": 1.74, "spin": 12.2, "autorotates": True},
            {"seed": "seed00", "mass_model": "paper", "outcome": "diverged",
             "message": "lattice Mach 0.41 at step 5300", "descent": None},
            {"seed": "seed60", "mass_model": "paper", "outcome": "infeasible",
             "message": "the seed does not fit the lattice: it reaches 20.0 cells", "descent": None},
        ]
    }  # fmt: skip
    (tmp_path / "sweep.json").write_text(json.dumps(sweep))
    rows = render("divergence-sweep", Path("sweep.json"), tmp_path).splitlines()
    assert rows[0] == "| seed | `shell` | `paper` |"
    assert rows[2] == (
        "| seed00 | 1.63 m/s, 0.5 rad/s, Mach 0.081 | **diverged**: lattice Mach 0.41 at step 5300 |"
    )
    assert rows[3] == (
        "| seed60 | **1.74 m/s, 12.2 rad/s, Mach 0.090, autorotates** | does not fit the lattice |"
    )
    counts = render("divergence-summary", Path("sweep.json"), tmp_path).splitlines()[2:]
    assert counts == [
        "| `shell` | 2 | 2 (10000 steps) | 0 | 0 | 0 | 0.090 | 1 |",
        "| `paper` | 2 | 0 | 1 | 1 | 0 | – | 0 |",
    ]


def test_the_convergence_table_sets_the_levels_side_by_side_with_the_richardson_estimates(
    tmp_path: Path,
) -> None:
    def flew(descent: float, spin: float, sign: int, auto: bool = False) -> dict[str, object]:
        return {"outcome": "flew", "descent": descent, "spin": spin, "spin_sign": sign,
                "coning_deg": 21.4, "autorotates": auto}  # fmt: skip

    study = {
        "flights": [
            {"seed": "seed90", "mass_model": "natural",
             "levels": {"1": flew(1.9, 13.0, 1), "2": flew(1.7, 22.0, 1, True),
                        "3": flew(1.65, 25.0, 1, True)},
             "richardson": {"descent": {"verdict": "monotone", "order": 2.0, "limit": 1.633},
                            "spin": {"verdict": "monotone", "order": 1.58, "limit": 26.5}}},
            {"seed": "seed100", "mass_model": "paper", "grid": 53,
             "levels": {"1": {"outcome": "infeasible", "message": "it does not fit the box"},
                        "2": flew(2.1, 4.0, 0)},
             "richardson": {"descent": None, "spin": None}},
        ],
        "counts": {"natural": {"1": {"flown": 7, "autorotate": 1, "median_wall_s": 33.0},
                               "2": {"flown": 7, "autorotate": 3, "median_wall_s": None}}},
    }  # fmt: skip
    (tmp_path / "c.json").write_text(json.dumps(study))
    rows = render("convergence", Path("c.json"), tmp_path).splitlines()
    assert rows[0] == (
        "| seed (box, where not 41³) | masses | 1 level | 2 levels | 3 levels | converged |"
    )
    assert rows[2] == (
        "| seed90 | `natural` | 1.90 m/s, 13.0 rad/s (+), 21° | **1.70 m/s, 22.0 rad/s (+), 21°** "
        "| **1.65 m/s, 25.0 rad/s (+), 21°** "
        "| descent 1.63 m/s (order 2.0); spin 26.5 rad/s (order 1.6) |"
    )
    assert rows[3] == (
        "| seed100 (53³) | `paper` | does not fit the lattice "
        "| 2.10 m/s, 4.0 rad/s (sense not held), 21° | not flown | – |"
    )
    counts = render("convergence-counts", Path("c.json"), tmp_path).splitlines()
    assert counts[0] == "| mass model | 1 level | 2 levels |"
    assert counts[2] == "| `natural` | 1 of 7 (0.6 min a flight) | 3 of 7 |"


def _anatomy_seed(key: str, found: bool, coms: tuple[float, float, float]) -> dict[str, object]:
    models = {
        m: {"nut_along_span": 0.05 * i, "com_along_span": c}
        for i, (m, c) in enumerate(zip(("shell", "paper", "natural"), coms, strict=True))
    }
    return {"key": key, "vertices": 5000, "nut_found": found, "vein_vertices": 0, "models": models}


def test_the_anatomy_table_gives_each_models_centre_of_mass_along_the_span(
    tmp_path: Path,
) -> None:
    seeds = [_anatomy_seed("seed70", True, (0.4835, 0.2598, 0.4119))]
    seeds.append(_anatomy_seed("disk", False, (0.5, 0.5, 0.5)))
    seeds[0]["vein_vertices"] = 868
    (tmp_path / "anatomy.json").write_text(json.dumps({"seeds": seeds}))
    lines = render("mass-model-anatomy", Path("anatomy.json"), tmp_path).splitlines()
    assert lines[0].count("|") == 10 and "| nut, `shell` | nut, `paper` |" in lines[0]
    assert lines[2] == "| seed70 | yes | 868 of 5000 | 0 % | 5 % | 10 % | 48 % | 26 % | 41 % |"
    assert lines[3].startswith("| disk | no (area centroid) | 0 of 5000 |")


def test_the_taylor_green_table_pairs_the_constants_of_each_lattice(tmp_path: Path) -> None:
    def run(grid: int, u0: float, c: float, ratio: float) -> dict[str, object]:
        return {"grid": grid, "steps": 10, "u0": u0, "smagorinsky": c, "ratio": ratio}

    runs = [run(16, 0.02, 0.14, 4.49), run(16, 0.02, 0.0, 1.0312), run(32, 0.005, 0.0, 0.991)]
    (tmp_path / "tg.json").write_text(json.dumps({"runs": runs}))
    lines = render("taylor-green-decay", Path("tg.json"), tmp_path).splitlines()
    assert lines[0].endswith("| rate / molecular, C = 0.14 | rate / molecular, C = 0 |")
    assert lines[2] == "| 16³ | 10 | 0.020 | 4.490 | 1.031 |"
    assert lines[3] == "| 32³ | 10 | 0.005 | – | 0.991 |"


def test_the_lbm_bench_takes_the_median_of_each_configurations_invocations(
    tmp_path: Path,
) -> None:
    line = {"kernels": "native", "grid": 41, "batch": 1, "steps": 500, "threads": 2}
    runs = [
        {**line, "run": "single", "mlups": m, "ms_per_step": 68.921 / m, "load_average": [a, 0, 0]}
        for m, a in ((40.0, 0.5), (50.0, 1.5), (44.0, 0.9))
    ] + [
        {
            **line,
            "run": "batch4",
            "batch": 4,
            "mlups": 46.0,
            "ms_per_step": 6.0,
            "load_average": [1.0, 0, 0],
        }
    ]
    (tmp_path / "bench.jsonl").write_text("\n".join(map(json.dumps, runs)) + "\n")
    rows = render("lbm-bench", Path("bench.jsonl"), tmp_path).splitlines()[2:]
    assert rows == [
        "| single | native, 41³, batch 1, 500 steps, 2 threads | 3 | 44.0 | 40.0–50.0 | 1.57 | 0.5–1.5 |",
        "| batch4 | native, 41³, batch 4, 500 steps, 2 threads | 1 | 46.0 | 46.0–46.0 | 6.00 | 1.0–1.0 |",
    ]
