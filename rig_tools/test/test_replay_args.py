"""Remapping entries of the replay node."""

from __future__ import annotations

import pytest
from rig_tools.params import ConfigError
from rig_tools.replay import parse_remaps


def test_remaps_parse() -> None:
    remaps = parse_remaps(["/a:=/b", "/rig/state:=/x/state"])
    assert remaps == {"/a": "/b", "/rig/state": "/x/state"}
    assert parse_remaps([]) == {}


@pytest.mark.parametrize("entry", ["/a=/b", "a:=/b", "/a:=b", ":=/b"])
def test_bad_remap_names_the_entry(entry: str) -> None:
    with pytest.raises(ConfigError, match="parameter remap"):
        parse_remaps([entry])
