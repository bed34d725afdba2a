"""bags/reference/: a deep knee bend and a gait bag for every bundled specimen.

Each bag must be what scripts/make_reference_bags.sh makes: the run of the
specimen "as tested" (its perturbed variant) with the script's seed, recorded
through the camera, readable by rosbags, and covering its activity.
"""

from __future__ import annotations

import math
import pathlib
import re

import numpy as np
import pytest
import yaml

from knee_bags.core import bagio, compare
from knee_solver.core.generate_specimens import SPECIMEN_NAMES

ROOT = pathlib.Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "bags" / "reference"
SCRIPT = ROOT / "scripts" / "make_reference_bags.sh"
ACTIVITIES = ("deep_knee_bend", "gait")
CAMERA_TOPIC = "/optotrak/kinematics"


def _script_seeds() -> dict[str, int]:
    return {name: int(seed) for name, seed in re.findall(r"^\s*(\w+)\) seed=(\d+) ;;", SCRIPT.read_text(), re.M)}


@pytest.mark.parametrize("activity", ACTIVITIES)
@pytest.mark.parametrize("specimen", SPECIMEN_NAMES)
def test_reference_bag_is_the_as_tested_run_of_the_bundled_specimen(specimen, activity):
    from rosbags.highlevel import AnyReader

    bag = REFERENCE / f"{specimen}_{activity}"
    assert (bag / "metadata.yaml").is_file(), f"{bag} missing: run scripts/make_reference_bags.sh {specimen}"
    reader = bagio.BagReader(bag)
    prov = reader.provenance()
    assert prov.activity == activity
    assert prov.seed == _script_seeds()[specimen]
    assert yaml.safe_load(prov.configs["specimen"])["name"] == f"{specimen}_as_tested"
    # camera kinematics at its frame rate over the run, and rosbags decodes them (strict CDR)
    duration_s = (reader.end_ns - reader.start_ns) * 1e-9
    rate_hz = yaml.safe_load(prov.configs["optotrak"])["frame_rate_hz"]
    topics = reader.topics
    assert topics[CAMERA_TOPIC].message_count > 0.9 * rate_hz * duration_s
    with AnyReader([bag]) as any_reader:
        conns = [c for c in any_reader.connections if c.topic == CAMERA_TOPIC]
        decoded = [any_reader.deserialize(raw, c.msgtype)
                   for k, (c, _, raw) in enumerate(any_reader.messages(connections=conns)) if k < 50]
    assert len(decoded) == 50
    # the run covers its activity: the flexion range of the activity's target
    target = yaml.safe_load(prov.configs["activity"])["targets"]["flexion_rad"]
    flexion_deg = np.degrees(compare.load_trajectory(bag).values["tf.flexion"])
    if activity == "deep_knee_bend":
        assert flexion_deg.max() > math.degrees(target["peak"]) - 3.0, flexion_deg.max()
        assert flexion_deg.min() < math.degrees(target["start"]) + 3.0, flexion_deg.min()
    else:
        assert flexion_deg.max() - flexion_deg.min() > 45.0, (flexion_deg.min(), flexion_deg.max())
