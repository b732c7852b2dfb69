"""A reproduction whose sweeps all fail (a solver step limit no case can meet): the map
claims are undetermined, say why, and ``iadsim reproduce`` exits 1 naming them."""

import json

import numpy as np

from iadsim.cli import main
from iadsim.sweep import dataset as sweep_dataset

#: Ten steps per output segment: no case of the paper's maps gets through its first one.
FAILING = ["--solver-option", "max_steps=10"]
#: The claims measured on the maps (the others use single runs and the validation table).
MAP_CLAIMS = {"stiff_constant_velocity", "stiff_free_flight", "moderate_stable",
              "soft_diverges_in_free_flight_only", "stable_cmq_removes_instability",
              "unstable_cmq_lowers_boundary", "divergence_boundary_unchanged",
              "gravity_negligible"}


def test_failed_sweeps_leave_the_map_claims_undetermined(tmp_path, capsys):
    code = main(["reproduce", "--quick", "--no-progress", *FAILING, "-o", str(tmp_path)])
    printed = capsys.readouterr().out
    assert code == 1
    for path in (tmp_path / "data").glob("*.nc"):
        status = sweep_dataset.read(path)["status"].values
        assert np.all(status == "failed"), path.name
    claims = {c["name"]: c for c in json.loads((tmp_path / "data" / "claims.json").read_text())}
    markdown = (tmp_path / "report.md").read_text()
    for name in MAP_CLAIMS:
        claim = claims[name]
        assert claim["verdict"] == "undetermined", claim
        assert claim["reason"].startswith("too few valid: "), claim
        assert "failed" in claim["reason"]
        assert f"undetermined: {name}: too few valid" in printed
        assert f"{name} is undetermined (too few valid" in markdown
    # the single runs do not use the sweeps' solver: their claims are still decided
    for name in set(claims) - MAP_CLAIMS:
        assert claims[name]["verdict"] != "undetermined", claims[name]
