"""Activity profiles: bundled files, waveform values, schedules vs the controllers' SetpointSchedule, CSV, errors, phases."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from kks_rig.core.activity import (ActivityError, PhaseDurations, activities_dir, load_activity, load_activity_csv,
                                   parse_activity, write_activity_csv)
from kks_rig.core.channels import CHANNELS
from kks_rig.core.setpoint import SetpointSchedule

DEG = math.pi / 180.0


@pytest.fixture(scope="module")
def dkb():
    return load_activity("deep_knee_bend")


@pytest.fixture(scope="module")
def gait():
    return load_activity("gait")


def test_bundled_profiles_drive_every_channel_with_the_quadriceps_in_position(dkb, gait):
    for profile in (dkb, gait):
        assert set(profile.channels) == set(CHANNELS)
        assert {n: c.mode for n, c in profile.channels.items() if c.mode == "position"} == {"quadriceps": "position"}
        assert "flexion_rad" in profile.targets
    assert dkb.cycle_s == 15.0 and dkb.duration_s == pytest.approx(2 + 2 + 1 + 15 + 3)
    assert gait.cycle_s == 10.0 and gait.cycles == 1
    assert gait.channels["quadriceps"].flexion_loop and gait.flexion_loop_channels == ("quadriceps",)
    text = (activities_dir() / "gait.yaml").read_text()
    assert "UNVERIFIED" in text and "ISO 14243-1" in text and "gives no numbers" in text


def test_deep_knee_bend_waveform_at_known_times(dkb):
    run0 = dkb.run_start_s
    peak_deg = 110.0
    flexion = dkb.target("flexion_rad", run0 + np.array([0.0, 3.75, 7.5, 15.0]))
    np.testing.assert_allclose(flexion, np.array([10.0, 0.5 * (10.0 + peak_deg), peak_deg, 10.0]) * DEG, atol=1e-7)
    # quadriceps feedforward travel: -34 mm per rad of flexion from zero travel at 0 rad, closed in the loop
    assert dkb.setpoint("quadriceps", run0 + 7.5) == pytest.approx(-0.034 * peak_deg * DEG, abs=1e-8)
    assert dkb.channels["quadriceps"].flexion_loop and dkb.flexion_loop_channels == ("quadriceps",)
    assert dkb.setpoint("hip_is", run0 + 4.2) == -200.0
    for channel in ("ankle_ie", "ankle_ml", "ankle_flexion"):
        assert np.all(dkb.setpoint(channel, np.linspace(0.0, dkb.duration_s, 50)) == 0.0)
    # phases: home ramp from an initial value, preload ramp, return ramp, then rest
    assert dkb.setpoint("hip_is", 1.0, initial=50.0) == pytest.approx(25.0)
    assert dkb.setpoint("hip_is", 3.0) == pytest.approx(-100.0)
    assert dkb.setpoint("hip_is", 21.5) == pytest.approx(-100.0)
    assert dkb.setpoint("hip_is", 30.0) == 0.0
    assert dkb.target("flexion_rad", 0.0) == dkb.target("flexion_rad", 40.0) == pytest.approx(10.0 * DEG)


def test_gait_waveform_at_table_knots_every_cycle(gait):
    gait = gait.with_cycles(3)
    T = gait.cycle_s
    for cycle in range(gait.cycles):
        t0 = gait.run_start_s + cycle * T
        assert gait.setpoint("hip_is", t0 + 0.13 * T) == pytest.approx(-150.0 - 0.3 * 2600.0)  # axial peak, compressive
        assert gait.setpoint("ankle_flexion", t0 + 0.45 * T) == 0.0                         # no A-P force
        assert gait.setpoint("ankle_ie", t0 + 0.40 * T) == pytest.approx(0.3 * 6.0)
        assert gait.target("flexion_rad", t0 + 0.73 * T) == pytest.approx(58.0 * DEG, abs=1e-6)
        assert gait.setpoint("hip_is", t0 + 0.80 * T) == pytest.approx(-150.0 - 0.3 * 168.0)  # swing
    flexion = gait.target("flexion_rad", gait.run_start_s + np.linspace(0.0, T, 1001))
    assert flexion.min() == pytest.approx(0.0) and flexion.max() == pytest.approx(58.0 * DEG, abs=1e-6)


@pytest.mark.parametrize("name", ["deep_knee_bend", "gait"])
def test_schedules_replayed_by_the_controllers_reproduce_the_profile(name):
    """SetpointSchedule (what the controller nodes run) fed the schedules gives the profile's setpoint."""
    profile = load_activity(name).with_cycles(2)
    t0, initial = 100.0, 7.0
    dt = 1e-3
    t = np.arange(0.0, profile.duration_s + 1.0, dt)
    samples = profile.sample_times()
    for channel, changes in profile.setpoint_schedules(t_start_s=t0).items():
        schedule = SetpointSchedule(initial)
        for change in changes:
            schedule.schedule(*change)
        replayed = np.array([schedule.value(t0 + x) for x in t])
        exact = profile.setpoint(channel, t, initial=initial)
        # linear interpolation between samples: |error| <= max|f''| h^2 / 8
        wave = profile.channels[channel].waveform
        fine = np.linspace(0.0, profile.cycle_s, 20001)
        f2 = np.abs(np.diff(wave.value(fine, profile.cycle_s), 2)).max() / (fine[1] - fine[0]) ** 2
        h = samples[1] - samples[0]
        bound = f2 * h * h / 8.0 + 1e-9
        assert np.abs(replayed - exact).max() <= bound, channel
        run0 = profile.run_start_s
        at_samples = run0 + np.concatenate([samples, samples[1:] + profile.cycle_s])
        idx = np.round(at_samples / dt).astype(int)
        assert np.allclose(t[idx], at_samples, atol=1e-9)
        np.testing.assert_allclose(replayed[idx], exact[idx], atol=1e-9)
    # constant channels need only their home, preload and return changes
    assert len(profile.setpoint_schedule("hip_is" if name == "deep_knee_bend" else "ankle_ml")) <= 3


def test_phase_lookup(dkb, gait, tmp_path):
    assert dkb.phase_at(-0.1).name == "pending"
    assert [dkb.phase_at(t).name for t in (0.0, 1.99, 2.0, 4.5, 5.0, 19.99, 20.0, 22.9, 23.0)] == \
        ["home", "home", "preload", "settle", "run", "run", "return", "return", "done"]
    gait = gait.with_cycles(3)
    state = gait.phase_at(gait.run_start_s + 12.5)
    assert (state.name, state.cycle) == ("run", 1) and state.cycle_time_s == pytest.approx(2.5)
    assert gait.phase_at(gait.run_start_s + 29.99).cycle == 2
    assert dkb.phase_at(3.0).cycle == -1 and math.isnan(dkb.phase_at(3.0).cycle_time_s)
    skipped = load_activity_csv(_csv(tmp_path), phases=PhaseDurations(home_s=1.0, preload_s=0.0))
    assert skipped.phase_at(1.0).name == "settle"       # a zero-length phase is never reported


def _csv(directory):
    path = directory / "user.csv"
    path.write_text("# user profile\ntime_s,hip_is,quadriceps,flexion_rad\n0.0,-100,0.0,0.2\n0.5,-300,-0.02,0.6\n"
                    "1.0,-100,0.0,0.2\n")
    return path


def test_csv_round_trip_keeps_values_and_schedules(dkb, gait, tmp_path):
    for profile in (dkb, gait):
        path = write_activity_csv(profile, tmp_path / f"{profile.name}.csv")
        back = load_activity_csv(path, cycles=profile.cycles, phases=profile.phases,
                                 modes={n: c.mode for n, c in profile.channels.items()})
        assert back.cycle_s == profile.cycle_s and set(back.channels) == set(profile.channels)
        t = profile.sample_times()
        for channel in profile.channels:
            np.testing.assert_array_equal(back.cycle_value(channel, t), profile.cycle_value(channel, t))
        np.testing.assert_array_equal(back.targets["flexion_rad"].value(t, back.cycle_s),
                                      profile.targets["flexion_rad"].value(t, profile.cycle_s))
        assert back.setpoint_schedules(t_start_s=3.0) == profile.setpoint_schedules(t_start_s=3.0)


def test_user_csv_defaults(tmp_path):
    profile = load_activity(_csv(tmp_path))
    assert profile.cycle_s == 1.0 and profile.sample_period_s == 0.5
    assert profile.channels["quadriceps"].mode == "position" and profile.channels["hip_is"].mode == "load"
    assert profile.setpoint("hip_is", profile.run_start_s + 0.25) == pytest.approx(-200.0)
    assert profile.target("flexion_rad", profile.run_start_s + 0.5) == pytest.approx(0.6)


def test_left_knee_mirrors_the_out_of_plane_channels(gait):
    left = gait.for_side("left")
    t = gait.run_start_s + 0.4
    assert left.setpoint("ankle_ie", t) == pytest.approx(-gait.setpoint("ankle_ie", t))
    assert left.setpoint("hip_is", t) == gait.setpoint("hip_is", t)
    assert left.setpoint("ankle_flexion", t) == gait.setpoint("ankle_flexion", t)
    assert left.for_side("left") is left


def test_feedforward_rereferenced_to_the_mounting_flexion(dkb):
    moved = dkb.with_flexion_at_zero_travel(0.26)
    assert moved.setpoint("quadriceps", moved.run_start_s) == pytest.approx(-0.034 * (10.0 * DEG - 0.26))
    assert moved.setpoint("quadriceps", 0.0) == moved.setpoint("quadriceps", moved.run_start_s)  # home follows


def _yaml_doc():
    return yaml.safe_load((activities_dir() / "deep_knee_bend.yaml").read_text())


@pytest.mark.parametrize("edit, field", [
    (lambda d: d["channels"].update(hip_iss=d["channels"]["hip_is"]), "channels.hip_iss"),
    (lambda d: d["channels"]["hip_is"].update(mode="force"), "channels.hip_is.mode"),
    (lambda d: d["channels"]["hip_is"].update(waveform={"type": "sine", "value": 1.0}),
     "channels.hip_is.waveform.type"),
    (lambda d: d["channels"]["hip_is"].update(waveform={"type": "constant"}), "channels.hip_is.waveform.value"),
    (lambda d: d["channels"]["hip_is"].update(waveform={"type": "constant", "value": "heavy"}),
     "channels.hip_is.waveform.value"),
    (lambda d: d["channels"]["ankle_ie"].update(waveform={"type": "table", "time_fraction": [0, 0.6, 0.5, 1],
                                                          "values": [0, 1, 2, 0]}),
     "channels.ankle_ie.waveform.time_fraction"),
    (lambda d: d["channels"]["ankle_ie"].update(waveform={"type": "table", "time_fraction": [0, 0.9],
                                                          "values": [0, 1]}),
     "channels.ankle_ie.waveform.time_fraction"),
    (lambda d: d.pop("targets"), "channels.quadriceps.waveform.type"),
    (lambda d: d["channels"]["quadriceps"]["waveform"].update(moment_arm_m=-0.04),
     "channels.quadriceps.waveform.moment_arm_m"),
    (lambda d: d.pop("cycle_s"), "cycle_s"),
    (lambda d: d.update(cycles=0), "cycles"),
    (lambda d: d.update(sample_period_s=20.0), "sample_period_s"),
    (lambda d: d.update(units={"length": "mm", "force": "N", "angle": "deg", "time": "s"}), "units"),
    (lambda d: d["phases"].update(settle_s=-1.0), "phases.settle_s"),
    (lambda d: d.update(speed=2), "speed"),
    (lambda d: d["targets"].update(varus_rad={"type": "constant", "value": 0.0}), "targets.varus_rad"),
    (lambda d: d.update(format="kneesim-activity/0"), "format"),
])
def test_bad_yaml_profile_errors_name_file_and_field(tmp_path, edit, field):
    doc = _yaml_doc()
    edit(doc)
    path = tmp_path / "broken.yaml"
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(ActivityError) as info:
        load_activity(path)
    message = str(info.value)
    assert message.startswith(f"{path}: {field}:"), message


@pytest.mark.parametrize("text, where", [
    ("time_s,hip_iss\n0,0\n1,0\n", "column 'hip_iss'"),
    ("t,hip_is\n0,0\n1,0\n", "line 1"),
    ("time_s,hip_is\n0,0\n0.5,1\n0.5,2\n", "line 4, column 'time_s'"),
    ("# comment\ntime_s,hip_is\n0,0\n1,heavy\n", "line 4, column 'hip_is'"),
    ("time_s,hip_is\n0,0\n1,0,3\n", "line 3"),
    ("time_s,hip_is\n0.1,0\n1,0\n", "line 2, column 'time_s'"),
    ("time_s,flexion_rad\n0,0\n1,0\n", "line 1"),
    ("time_s,hip_is,hip_is\n0,0,0\n1,0,0\n", "line 1"),
    ("time_s,hip_is\n0,0\n", "<file>"),
])
def test_bad_csv_errors_name_file_line_and_column(tmp_path, text, where):
    path = tmp_path / "user.csv"
    path.write_text(text)
    with pytest.raises(ActivityError) as info:
        load_activity(path)
    assert str(info.value).startswith(f"{path}: {where}"), str(info.value)


def test_unknown_bundled_name_lists_the_known_ones():
    with pytest.raises(ActivityError, match="deep_knee_bend"):
        load_activity("moonwalk")
    with pytest.raises(ActivityError, match="only apply to CSV"):
        load_activity("gait", cycles=2)
    assert load_activity("gait").with_cycles(5).cycles == 5
    with pytest.raises(ActivityError, match="cycles"):
        load_activity("gait").with_cycles(0)


def test_parse_activity_rejects_a_non_mapping():
    with pytest.raises(ActivityError, match="<top>"):
        parse_activity(["not", "a", "mapping"], source="x.yaml")


def test_only_bundled_names_and_profiles_on_the_activity_path_may_be_run(tmp_path):
    from kks_rig.core.activity import activity_path_problem

    inside = tmp_path / "lab" / "my_bend.yaml"
    assert activity_path_problem("deep_knee_bend", [tmp_path / "lab"]) is None
    assert activity_path_problem(str(inside), [tmp_path / "lab"]) is None
    assert activity_path_problem(str(tmp_path / "lab" / "sub" / "x.csv"), [tmp_path / "lab"]) is None
    outside = activity_path_problem("/etc/passwd", [tmp_path / "lab"])
    assert outside is not None and "not a bundled activity name" in outside
    escape = activity_path_problem(str(tmp_path / "lab" / ".." / "other.yaml"), [tmp_path / "lab"])
    assert escape is not None and "outside the activity path" in escape and "activity_path parameter" in escape
    assert "empty" in activity_path_problem("", [tmp_path])
