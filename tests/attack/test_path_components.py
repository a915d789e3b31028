"""Names that become path components stay one component (issue item 1)."""

from __future__ import annotations

import pytest

from runtime.base.errors import InputFileError
from runtime.campaign.spec import load_campaign
from tests.attack._helpers import write

CAMPAIGN = """name = {name}
scenario = "line-circle"
controllers = ["ra-smc", "smc"]
draws = 2
seed = 1
duration = 0.05

[success]
peak_l = 0.02
"""


@pytest.mark.parametrize(
    "name", ['"q/../../old"', '".."', '"../x"', '"a/b"', '".hidden"', '"a\\\\b"', '"a\\u0000b"']
)
def test_a_campaign_name_that_leaves_its_folder_is_refused(tmp_path, name) -> None:
    path = write(tmp_path / "c.toml", CAMPAIGN.format(name=name))
    with pytest.raises(InputFileError) as info:
        load_campaign(path)
    assert info.value.key == "name" and str(path) in str(info.value)


@pytest.mark.parametrize("name", ['"robustness-2"', '"rb$(touch X)"', '"délai 50 ms"'])
def test_other_campaign_names_stay_one_path_component(tmp_path, name) -> None:
    campaign = load_campaign(write(tmp_path / "c.toml", CAMPAIGN.format(name=name)))
    out = tmp_path / "results" / f"campaign-{campaign.name}"
    assert out.parent == tmp_path / "results" and out.resolve().parent == out.parent.resolve()
