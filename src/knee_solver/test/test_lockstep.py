"""Lockstep book-keeping: a tick completes only when every registered controller answered."""

import pytest

from knee_solver.core.lockstep import Command, LockstepBook


def cmd(channel, tick, value=0.0):
    return Command(channel=channel, tick=tick, mode=1, command=value, setpoint=value)


def test_tick_completes_when_every_registered_channel_answered():
    book = LockstepBook(channels=("hip_is", "ankle_ie", "quadriceps"))
    assert book.register("hip_is", "/hip")[0] and book.register("quadriceps", "/quad")[0]
    book.begin_tick(0, wall_time_s=0.0)
    assert book.missing() == ["hip_is", "quadriceps"]
    assert book.offer(cmd("hip_is", 0))
    assert not book.complete()
    assert not book.offer(cmd("quadriceps", 1))  # answer to another tick is ignored
    assert not book.offer(cmd("ankle_ie", 0))    # not registered
    assert book.offer(cmd("quadriceps", 0))
    assert book.complete()
    book.begin_tick(1, wall_time_s=0.01)
    assert book.missing() == ["hip_is", "quadriceps"]
    assert book.latest["hip_is"].tick == 0


def test_registration_rules():
    book = LockstepBook(channels=("hip_is",))
    ok, message = book.register("knee", "/x")
    assert not ok and "unknown channel 'knee'" in message
    assert book.register("hip_is", "/a")[0]
    assert book.register("hip_is", "/a")[0]  # same controller re-registering is fine
    ok, message = book.register("hip_is", "/b")
    assert not ok and "already driven by /a" in message


def test_watchdog_reports_only_channels_that_kept_the_tick_waiting():
    book = LockstepBook(channels=("a", "b"), watchdog_timeout_s=0.5)
    book.register("a", "/a")
    book.register("b", "/b")
    book.begin_tick(7, wall_time_s=10.0)
    book.offer(cmd("a", 7))
    assert book.overdue(10.4) == []
    assert book.overdue(10.6) == ["b"]
    book.unregister("b")
    assert book.complete()


def test_ticks_must_advance():
    book = LockstepBook(channels=("a",))
    book.begin_tick(3, 0.0)
    with pytest.raises(ValueError, match="not after"):
        book.begin_tick(3, 0.0)
    with pytest.raises(ValueError, match="watchdog_timeout_s"):
        LockstepBook(channels=("a",), watchdog_timeout_s=0.0)
