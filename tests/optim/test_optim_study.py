"""``samara study spaces``: the samples it submits for each design space."""

from __future__ import annotations

import numpy as np
import pytest

from services.study import StudyPlan, base_specs, ffd_specs, propeller_specs, shape_space_specs
from shared.optim.space import WeightSpace
from shared.schemas import SimulationSpec, WeightMode
from shared.shapes.library import BUILTIN_DIR

pytestmark = pytest.mark.skipif(
    not (BUILTIN_DIR / "momenta.npz").exists(), reason="the built-in library is not built yet"
)

BASES = ["single_wing", "paired_wings", "ribbon"]


def _plan(seed: int = 0) -> StudyPlan:
    return StudyPlan("spin", 4, seed, "builtin", BASES, SimulationSpec(grid=16, steps=10))


def test_each_space_gets_n_seeded_samples() -> None:
    plan = _plan()
    assert [s.sample_id for s in base_specs(plan)] == [f"base-{b}" for b in BASES]
    ours = shape_space_specs(plan)
    space = WeightSpace(BASES, WeightMode.arbitrary)
    assert len(ours) == 4 and all(
        space.contains(np.array(list(s.weights.weights.values()))) for s in ours
    )
    props = propeller_specs(plan)
    assert {s.design.space for s in props if s.design} == {"propeller"} and len(props) == 4
    cages = ffd_specs(plan, base_specs(plan)[2], [])
    assert all(s.design is not None and s.weights.weights == {"ribbon": 1.0} for s in cages)
    assert len({s.sample_id for s in ours + props + cages}) == 12
    # Seeded: the same plan draws the same samples and α, another seed others.
    assert shape_space_specs(_plan()) == ours and propeller_specs(_plan()) == props
    assert shape_space_specs(_plan(1)) != ours
    assert len({s.alpha for s in ours}) == 4


def test_study_refuses_bad_input() -> None:
    from typer.testing import CliRunner

    from cli import _assemble
    from cli.apps import app

    _assemble()
    for args, message in (
        (["--n", "0", "--grid", "16", "--steps", "5"], "--n must be positive"),
        (["--bases", "single_wing,nope"], "no seed(s): nope"),
        (["--task", "glide"], "unknown task kind"),
    ):
        result = CliRunner().invoke(app, ["study", "spaces", *args, "--json"])
        assert result.exit_code == 2 and message in result.stderr and result.stdout == ""
