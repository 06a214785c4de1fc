"""`channel.propagation`: the statistical default changes nothing; physical fields are validated at
load with errors that name the field."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from auvform.config.loader import channel_from_data, mission_from_data, resolved_config
from auvform.errors import ConfigError
from auvform.messages import BatchKind
from auvform.recording.schemas import PHYSICAL_SCHEMAS, SCHEMAS, schema_bytes


def _raw() -> dict:
    path = Path(__file__).parents[2] / "mission" / "formation_change_acoustic.yaml"
    return yaml.safe_load(path.read_text())


def test_statistical_is_the_default_and_resolves_as_before() -> None:
    plain = mission_from_data(_raw())
    spelled = mission_from_data(_raw(), ["channel.propagation.model=statistical"])
    assert plain.channel.propagation is None and spelled.channel == plain.channel
    assert resolved_config(spelled) == resolved_config(plain)
    assert "propagation" not in resolved_config(plain)["channel"]


def test_statistical_logs_keep_their_modem_schema() -> None:
    modem = schema_bytes(BatchKind.MODEM.schema)
    for new in (b"below_threshold", b"bit_errors", b"interference"):
        assert new not in modem
        assert new in schema_bytes(BatchKind.MODEM.schema, physical=True)
    assert BatchKind.LINK.schema not in SCHEMAS and BatchKind.LINK.schema in PHYSICAL_SCHEMAS


def test_a_preset_gives_a_physical_channel_and_overrides_reach_inside_it() -> None:
    m = mission_from_data(_raw(), ["channel=desert_bpsk", "channel.propagation.noise.shipping=1"])
    prop = m.channel.propagation
    assert prop is not None and prop.physical
    assert prop.noise.shipping == 1.0 and prop.modem.source_level_db == 135.0
    assert m.channel.bit_rate == 4800.0
    assert "propagation" in resolved_config(m)["channel"]


def test_mackenzie_sets_the_sound_speed() -> None:
    ch = channel_from_data({"preset": "unetstack_basic"}, ["channel.propagation.water.temperature_c=5"])
    assert ch.sound_speed == pytest.approx(1470.0, abs=3.0)  # colder water, slower sound


@pytest.mark.parametrize(("override", "field"), [
    ("channel.propagation.modem.bandwidth_hz=30000", "channel.propagation.modem.bandwidth_hz"),
    ("channel.propagation.modem.source_level_db=-1", "channel.propagation.modem.source_level_db"),
    ("channel.propagation.water.salinity_ppt=500", "channel.propagation.water.salinity_ppt"),
    ("channel.propagation.water.temperature_c=90", "channel.propagation.water.temperature_c"),
    ("channel.propagation.noise.shipping=2", "channel.propagation.noise.shipping"),
    ("channel.propagation.noise.wind_mps=-3", "channel.propagation.noise.wind_mps"),
    ("channel.propagation.spreading=7", "channel.propagation.spreading"),
    ("channel.propagation.absorption=urick", "channel.propagation.absorption"),
    ("channel.propagation.modem.modulation=qam", "channel.propagation.modem.modulation"),
    ("channel.propagation.fading.model=nakagami", "channel.propagation.fading.model"),
    ("channel.propagation.fading.k=-1", "channel.propagation.fading.k"),
    ("channel.propagation.model=ray_tracing", "channel.propagation.model"),
    ("channel.propagation.modem.carrier_hz=abc", "channel.propagation.modem.carrier_hz"),
    ("channel.propagation.colour=blue", "channel.propagation.colour"),
])
def test_bad_values_name_their_field(override: str, field: str) -> None:
    with pytest.raises(ConfigError) as err:
        mission_from_data(_raw(), ["channel=desert_bpsk", override], source="m.yaml")
    assert err.value.field == field
    assert str(err.value).startswith(f"m.yaml: {field}: ")
    assert err.value.exit_code == 2


def test_eb_n0_from_the_bandwidth_ratio_needs_a_bit_rate() -> None:
    with pytest.raises(ConfigError) as err:
        channel_from_data({"preset": "micromodem_phy", "bit_rate": None})
    assert err.value.field == "channel.propagation.modem.ebn0"


def test_channel_from_data_refuses_other_fields() -> None:
    with pytest.raises(ConfigError, match="channel"):
        channel_from_data({"preset": "desert_bpsk"}, ["seed=3"])
