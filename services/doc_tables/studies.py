"""The other studies' tables: ``samara study optimizers``' comparison, ``samara study
fidelity``'s seeds, the divergence sweep's flights, the vein sweep's, the mass models'
anatomy and the subgrid term's Taylor–Green decay, each from the JSON its study or script
wrote."""

from __future__ import annotations

import statistics
from typing import Any

from services.doc_tables.cells import blend, number, spread, table

OPTIMISER_NAMES: dict[str, str] = {
    "zerograds": "ZeroGrads",
    "zerograds_replay": "ZeroGrads with replay",
    "cmaes": "CMA-ES",
    "tpe": "TPE",
    "random": "random search",
}
"""How the optimiser variants are named in a table."""


def optimiser_comparison(report: dict[str, Any]) -> str:
    """``samara study optimizers``'s report: per variant the median, best and worst of its
    runs' re-flown means and their spread; the start's own re-flown mean above them."""
    rows: list[tuple[object, ...]] = []
    start = report["start"]
    rows.append(
        (
            f"start ({blend(start['weights'])})",
            f"{number(start['mean'], 3)} (one design; std {spread(start['spread'], 3)} "
            f"over its {start['done']} flights)",
            "",
            "",
            "",
        )
    )
    for name, row in report["optimizers"].items():
        rows.append(
            (
                OPTIMISER_NAMES.get(name, name),
                *(number(row[k], 3) for k in ("median", "best", "worst", "spread")),
            )
        )
    runs = len(report["seeds"])
    header = (
        "optimiser",
        f"median of the {runs} runs' re-flown means ({report['kind']} loss)",
        "best run",
        "worst run",
        "std over runs",
    )
    return table(header, rows)


def fidelity_study(summary: dict[str, Any]) -> str:
    """``samara study fidelity``'s ``summary.json``: each seed's tail figures, its motion
    pattern and whether it autorotates (``shared.sim.motion``)."""
    rows: list[tuple[object, ...]] = []
    for s in summary["seeds"]:
        if s["diverged"] is not None:
            rows.append((s["key"], "–", "–", "–", "–", "–", s["pattern"], "no"))
            continue
        rows.append(
            (
                s["key"],
                number(s["descent_speed"], 2),
                number(s["spin_rate"], 1),
                "yes" if s["spin_sign_held"] else "no",
                number(s["lateral_sway"], 2),
                number(s["axis_offset"], 2),
                s["pattern"],
                "**yes**" if s["autorotates"] else "no",
            )
        )
    header = (
        "seed",
        "descent (m/s)",
        "spin \\|ω_z\\| (rad/s)",
        "sense held",
        "sway (m/s)",
        "axis offset",
        "pattern",
        "autorotates",
    )
    return table(header, rows)


def _sweep_models(sweep: dict[str, Any]) -> list[str]:
    """The sweep's mass models, in the order it flew them."""
    return list(dict.fromkeys(f["mass_model"] for f in sweep["flights"]))


def _sweep_cell(flight: dict[str, Any] | None) -> str:
    """One flight of the sweep in a cell: descent, spin and highest lattice Mach where it
    flew; why not where it did not."""
    if flight is None:
        return "not flown"
    if flight["outcome"] == "flew":
        cell = (
            f"{number(flight['descent'], 2)} m/s, {number(flight['spin'], 1)} rad/s, "
            f"Mach {number(flight['max_mach'], 3)}"
        )
        return f"**{cell}, autorotates**" if flight.get("autorotates") else cell
    message = flight.get("message") or ""
    if flight["outcome"] == "infeasible" and "does not fit" in message:
        return "does not fit the lattice"
    return f"**{flight['outcome']}**: {message}".replace("|", "\\|")


def divergence_sweep(sweep: dict[str, Any]) -> str:
    """``docs/data/divergence/collect.py``'s JSON: a row per seed, a column per mass model;
    each flight's tail descent and mean |ω_z| and its highest lattice Mach number where it
    flew the whole flight, its outcome where it did not."""
    models = _sweep_models(sweep)
    by_seed: dict[str, dict[str, dict[str, Any]]] = {}
    for f in sweep["flights"]:
        by_seed.setdefault(f["seed"], {})[f["mass_model"]] = f
    rows: list[tuple[object, ...]] = [
        (seed, *(_sweep_cell(flights.get(m)) for m in models)) for seed, flights in by_seed.items()
    ]
    return table(("seed", *(f"`{m}`" for m in models)), rows)


def divergence_summary(sweep: dict[str, Any]) -> str:
    """``docs/data/divergence/collect.py``'s JSON by mass model: the flights, how many flew
    the whole flight, diverged, or did not fit the lattice, the highest lattice Mach number
    of those that flew, and how many autorotate."""
    rows: list[tuple[object, ...]] = []
    for model in _sweep_models(sweep):
        flights = [f for f in sweep["flights"] if f["mass_model"] == model]
        flew = [f for f in flights if f["outcome"] == "flew"]
        diverged = sum(f["outcome"] == "diverged" for f in flights)
        unfit = sum("does not fit" in (f.get("message") or "") for f in flights)
        steps = ", ".join(str(n) for n in sorted({f["steps"] for f in flew}))
        rows.append(
            (
                f"`{model}`",
                len(flights),
                f"{len(flew)} ({steps} steps)" if flew else "0",
                diverged,
                unfit,
                len(flights) - len(flew) - diverged - unfit,
                number(max((f["max_mach"] for f in flew), default=None), 3),
                sum(bool(f.get("autorotates")) for f in flew),
            )
        )
    header = (
        "mass model",
        "flights",
        "flew the whole flight",
        "diverged",
        "did not fit the lattice",
        "refused otherwise",
        "highest lattice Mach",
        "autorotate",
    )
    return table(header, rows)


def vein_sweep(sweep: dict[str, Any]) -> str:
    """``docs/data/autorotation/vein.py``'s JSON: for each flight of the built-in wing its
    vein's edge and share, its lattice, the tail's mean ω_z (signed) and |ω_z|, whether the
    sense held, the descent, the tilt of the wing's normal, and the autorotation criterion."""
    rows: list[tuple[object, ...]] = []
    for f in sweep["flights"]:
        lattice = f"{f['grid']}³, {f['steps']:,} steps"
        if "diverged" in f:
            rows.append(
                (
                    f["edge"],
                    number(f["vein_fraction"], 2),
                    lattice,
                    f["diverged"],
                    "–",
                    "–",
                    "–",
                    "–",
                    "no",
                )
            )
            continue
        rows.append(
            (
                f["edge"],
                number(f["vein_fraction"], 2),
                lattice,
                number(f["mean_omega_z_rad_s"], 1),
                number(f["spin_rate"], 1),
                "yes" if f["spin_sign_held"] else "no",
                number(f["descent_speed"], 2),
                number(f["tilt_deg"], 0),
                "**yes**" if f["autorotates"] else "no",
            )
        )
    header = (
        "vein edge",
        "vein share",
        "lattice",
        "mean ω_z (rad/s)",
        "mean \\|ω_z\\| (rad/s)",
        "sense held",
        "descent (m/s)",
        "tilt (°)",
        "autorotates",
    )
    return table(header, rows)


def _span_share(value: float) -> str:
    return f"{number(100 * value, 0)} %"


def mass_model_anatomy(anatomy: dict[str, Any]) -> str:
    """``docs/data/mass-models/anatomy.py``'s JSON: per seed whether a bulb stands out and
    the vein's size (``shared.sim.anatomy``), and where each mass model puts the nut and
    the centre of mass along the span (0 % the root, 100 % the tip)."""
    models = ("shell", "paper", "natural")
    rows: list[tuple[object, ...]] = []
    for s in anatomy["seeds"]:
        placed = s["models"]
        rows.append(
            (
                s["key"],
                "yes" if s["nut_found"] else "no (area centroid)",
                f"{s['vein_vertices']} of {s['vertices']}",
                *(_span_share(placed[m]["nut_along_span"]) for m in models),
                *(_span_share(placed[m]["com_along_span"]) for m in models),
            )
        )
    header = (
        "seed",
        "bulb found",
        "vein vertices",
        *(f"nut, `{m}`" for m in models),
        *(f"centre of mass, `{m}`" for m in models),
    )
    return table(header, rows)


def taylor_green_decay(report: dict[str, Any]) -> str:
    """``docs/data/mass-models/viscosity.py``'s JSON: per lattice and amplitude the energy
    decay rate of the Taylor–Green vortex over the molecular 2ν|k|², for each Smagorinsky
    constant flown."""
    constants = sorted({r["smagorinsky"] for r in report["runs"]}, reverse=True)
    cases: dict[tuple[int, int, float], dict[float, float]] = {}
    for r in report["runs"]:
        cases.setdefault((r["grid"], r["steps"], r["u0"]), {})[r["smagorinsky"]] = r["ratio"]
    rows: list[tuple[object, ...]] = [
        (
            f"{grid}³",
            steps,
            number(u0, 3),
            *(number(by_c[c], 3) if c in by_c else "–" for c in constants),
        )
        for (grid, steps, u0), by_c in cases.items()
    ]
    header = (
        "lattice",
        "steps",
        "u₀ (lattice)",
        *(f"rate / molecular, C = {c:g}" for c in constants),
    )
    return table(header, rows)


def lbm_bench(runs: list[dict[str, Any]]) -> str:
    """``samara bench lbm --json`` lines, each tagged with its configuration's ``run`` name
    (``docs/data/performance/bench.sh``): per configuration, in the order first met, the
    median over its invocations of MLUPS (the batch's aggregate) and of ms a step, the range of
    MLUPS, and the range of the 1-minute load average the invocations saw."""
    groups: dict[str, list[dict[str, Any]]] = {}
    for r in runs:
        groups.setdefault(r["run"], []).append(r)
    rows: list[tuple[object, ...]] = []
    for name, group in groups.items():
        first = group[0]
        mlups = sorted(r["mlups"] for r in group)
        loads = [r["load_average"][0] for r in group]
        rows.append(
            (
                name,
                f"{first['kernels']}, {first['grid']}³, batch {first['batch']}, "
                f"{first['steps']:,} steps, {first['threads']} threads",
                len(group),
                number(statistics.median(mlups), 1),
                f"{number(mlups[0], 1)}–{number(mlups[-1], 1)}",
                number(statistics.median(r["ms_per_step"] for r in group), 2),
                f"{number(min(loads), 1)}–{number(max(loads), 1)}",
            )
        )
    header = (
        "run",
        "configuration",
        "invocations",
        "median MLUPS",
        "MLUPS range",
        "median ms a step",
        "load average",
    )
    return table(header, rows)


def _convergence_cell(flight: dict[str, Any] | None) -> str:
    """One flight of the convergence study: descent, spin with its sense where held, coning;
    bold where it autorotates; why not where it did not fly."""
    if flight is None:
        return "not flown"
    if flight["outcome"] != "flew":
        message = flight.get("message") or ""
        if "does not fit" in message:
            return "does not fit the lattice"
        return f"**{flight['outcome']}**".replace("|", "\\|")
    sense = {1: " (+)", -1: " (−)"}.get(flight["spin_sign"], " (sense not held)")
    cell = (
        f"{number(flight['descent'], 2)} m/s, {number(flight['spin'], 1)} rad/s{sense}, "
        f"{number(flight['coning_deg'], 0)}°"
    )
    return f"**{cell}**" if flight["autorotates"] else cell


def _richardson_cell(estimates: dict[str, dict[str, Any] | None]) -> str:
    parts = []
    for name, unit, digits in (("descent", "m/s", 2), ("spin", "rad/s", 1)):
        got = estimates.get(name)
        if got is None:
            continue
        if got["limit"] is None:
            parts.append(f"{name}: {got['verdict']}")
        elif got["order"] is None:
            parts.append(f"{name} {number(got['limit'], digits)} {unit} ({got['verdict']})")
        else:
            parts.append(
                f"{name} {number(got['limit'], digits)} {unit} (order {number(got['order'], 1)})"
            )
    return "; ".join(parts) if parts else "–"


def convergence_study(study: dict[str, Any]) -> str:
    """``docs/data/convergence/collect.py``'s JSON: a row per seed and mass model (its box
    where it is not 41³), a column per number of levels (tail descent, mean |ω_z| and its
    sense, coning; bold where it autorotates), and the Richardson estimates where all three
    levels flew."""
    levels = sorted({int(n) for f in study["flights"] for n in f["levels"]})
    rows: list[tuple[object, ...]] = [
        (
            f["seed"] if f.get("grid") in (None, 41) else f"{f['seed']} ({f['grid']}³)",
            f"`{f['mass_model']}`",
            *(_convergence_cell(f["levels"].get(str(n))) for n in levels),
            _richardson_cell(f["richardson"]),
        )
        for f in study["flights"]
    ]
    names = {1: "1 level", 2: "2 levels", 3: "3 levels"}
    header = (
        "seed (box, where not 41³)",
        "masses",
        *(names.get(n, f"{n} levels") for n in levels),
        "converged",
    )
    return table(header, rows)


def convergence_counts(study: dict[str, Any]) -> str:
    """``docs/data/convergence/collect.py``'s JSON: per mass model and number of levels, how
    many of the single wings flew the whole flight and how many of them autorotate, and the
    median wall time of a flight."""
    rows: list[tuple[object, ...]] = []
    for model, by_level in study["counts"].items():
        cells = []
        for _, c in sorted(by_level.items()):
            wall = c.get("median_wall_s")
            cost = "" if wall is None else f" ({number(wall / 60.0, 1)} min a flight)"
            cells.append(f"{c['autorotate']} of {c['flown']}{cost}")
        rows.append((f"`{model}`", *cells))
    levels = sorted({int(n) for by_level in study["counts"].values() for n in by_level})
    header = ("mass model", *(f"{n} level{'s' if n > 1 else ''}" for n in levels))
    return table(header, rows)
