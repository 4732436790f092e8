"""The hopping part of `jimi demo`: JIMI hops, and the bag holds every step it says it wrote."""

from pathlib import Path

from rosbags.highlevel import AnyReader

from jimi_bringup.bag.typestore import workspace_typestore
from jimi_bringup.hopping_demo import TOPICS, TRUTH_TOPIC, run_hopping


def test_hopping_run_hops_without_falling_and_the_bag_reads_back(tmp_path: Path) -> None:
    bag = tmp_path / 'hopping'
    result = run_hopping(bag, in_place_s=3.0, forward_s=0.0)
    assert not result.fallen, result.fall_reason
    # ~0.5 s per hop after the drop: at least 4 hops in 3 s, apex near the 10 cm default.
    assert result.hops >= 4
    steady = result.apex_heights[2:]
    assert steady and all(0.05 < a < 0.15 for a in steady)
    assert abs(result.mean_speed_in_place) < 0.1  # in place: no drift faster than 0.1 m/s
    with AnyReader([bag], default_typestore=workspace_typestore()) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        assert counts == result.messages
        assert set(counts) == set(TOPICS)
        truth = [c for c in reader.connections if c.topic == TRUTH_TOPIC]
        z = [reader.deserialize(d, c.msgtype).com_z for c, _, d in reader.messages(truth)]
    # The CoM stays well above the fall threshold and rises and falls with every hop.
    assert min(z) > 0.5 and max(z) - min(z) > 0.05


def test_hopping_run_refuses_an_existing_bag_folder(tmp_path: Path) -> None:
    import pytest

    (tmp_path / 'hopping').mkdir()
    with pytest.raises(FileExistsError, match='bag folder exists'):
        run_hopping(tmp_path / 'hopping', in_place_s=0.1, forward_s=0.0)
