"""Deadlock: waiting cycles and standstills that last, not brief stops or planned holds."""

from taxitest.traffic.deadlock import DeadlockDetector, Member

SAFE = {("a", "b"): 20.0, ("a", "c"): 20.0, ("b", "c"): 20.0, ("a", "tug"): 10.0, ("b", "tug"): 10.0}


def run(detector, frames, dt=0.5):
    found = None
    for k, members in enumerate(frames):
        found = detector.update(k * dt, members) or found
    return found


def stuck_pair(t_count, speed=0.0):
    return [[Member("a", 0, 0, speed), Member("b", 25, 0, speed)] for _ in range(t_count)]


def test_two_aircraft_stopped_waiting_for_each_other_are_a_deadlock_after_the_hold_time():
    det = DeadlockDetector(SAFE, hold_s=10.0)
    assert run(det, stuck_pair(20)) is None  # 9.5 s
    found = run(DeadlockDetector(SAFE, hold_s=10.0), stuck_pair(22))
    assert found is not None and found.members == ("a", "b") and found.since == 0.0
    assert "a waits for b 25.0 m away" in found.reason and "b waits for a" in found.reason


def test_a_brief_mutual_stop_is_not_a_deadlock():
    frames = stuck_pair(15) + [[Member("a", 0, 0, 1.0), Member("b", 25, 0, 0.0)]] + stuck_pair(15)
    assert run(DeadlockDetector(SAFE, hold_s=10.0), frames) is None


def test_planned_holds_and_far_apart_stops_are_not_deadlocks():
    holding = [[Member("a", 0, 0, 0.0, moving_plan=False), Member("b", 25, 0, 0.0)] for _ in range(40)]
    assert run(DeadlockDetector(SAFE, hold_s=10.0), holding) is None
    apart = [[Member("a", 0, 0, 0.0), Member("b", 100, 0, 0.0)] for _ in range(40)]
    assert run(DeadlockDetector(SAFE, hold_s=10.0), apart) is None


def test_waiting_behind_a_finished_aircraft_is_a_standstill():
    frames = [[Member("a", 0, 0, 0.0), Member("b", 30, 0, 0.0, finished=True)] for _ in range(40)]
    found = run(DeadlockDetector(SAFE, hold_s=10.0), frames)
    assert found is not None and found.members == ("a",)


def test_waiting_for_a_vehicle_that_still_moves_is_not_a_deadlock():
    moving = [[Member("a", 0, 0, 0.0), Member("tug", 12, 0, 2.0, scripted=True)] for _ in range(40)]
    assert run(DeadlockDetector(SAFE, hold_s=10.0), moving) is None
    parked = [[Member("a", 0, 0, 0.0), Member("tug", 12, 0, 0.0, scripted=True, still_for_good=True)]
              for _ in range(40)]
    assert run(DeadlockDetector(SAFE, hold_s=10.0), parked).members == ("a",)


def test_a_cycle_of_three():
    frames = [[Member("a", 0, 0, 0.0), Member("b", 30, 0, 0.0), Member("c", 15, 26, 0.0)] for _ in range(40)]
    found = run(DeadlockDetector(SAFE, hold_s=10.0), frames)
    assert found is not None and set(found.members) <= {"a", "b", "c"} and len(found.members) >= 2
