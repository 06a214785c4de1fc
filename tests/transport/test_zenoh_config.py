"""How our processes configure Zenoh (no session is opened)."""

from __future__ import annotations

from pathlib import Path

from auvform.transport.zenoh_session import AGENT_BATCH_SIZE, ZENOH_BATCH_SIZE, make_config


def _batch(conf) -> int:
    return int(conf.get_json("transport/link/tx/batch_size"))


def test_agents_use_small_batches_others_keep_zenohs_default() -> None:
    assert _batch(make_config("client")) == ZENOH_BATCH_SIZE
    assert _batch(make_config("client", batch_size=AGENT_BATCH_SIZE)) == AGENT_BATCH_SIZE
    assert make_config("client").get_json("scouting/multicast/enabled") == "false"


def test_a_users_config_file_keeps_its_own_batch_size(tmp_path: Path) -> None:
    path = tmp_path / "zenoh.json5"
    path.write_text('{transport: {link: {tx: {batch_size: 16384}}}}')
    assert _batch(make_config("client", config_file=path, batch_size=AGENT_BATCH_SIZE)) == 16384
