"""CollisionTest: classification and LB1 / LB2 de-duplication (metrics spec §2.7)."""

import dataclasses

from harness.criteria.collision import CollisionTest
from harness.world.state import ActorClass, Collision
from metrics.profiles import LB1_CRITERIA, LB2_CRITERIA
from metrics.records import ActorKind, EventKind

LB1 = LB1_CRITERIA.collision
LB2 = LB2_CRITERIA.collision
WALL = 9000  # a layout element id that is no actor: map geometry (CARLA's id 0)


def _hit(other_id, kind=ActorKind.VEHICLE, ego_speed=5.0):
    return Collision(other_id, kind, (0.0, 0.0, 0.0), ego_speed, 0.0)


def _run(kit, thresholds, script, actors=None):
    """script: list of (t, x, contacts); returns every event."""
    test, town, events = CollisionTest(thresholds), kit.FakeTown(), []
    for t, x, contacts in script:
        events += test.update(kit.make_tick(town, t, x, collisions=contacts, actors=actors))
    return events


def test_a_lasting_contact_counts_once_in_both_profiles(kit):
    # 10 ticks of contact with vehicle 7 while driving 0.5 m per tick
    script = [(k / 20, 0.5 * k, [_hit(7)]) for k in range(10)]
    for thresholds in (LB1, LB2):
        events = _run(kit, thresholds, script)
        assert len(events) == 1
        e = events[0]
        assert e.kind is EventKind.COLLISION_VEHICLE and e.other_id == 7
        assert e.other_class is ActorKind.VEHICLE
        assert e.t == 0.0 and e.location == (0.0, kit.EAST_Y, 0.0)  # the ego, not the contact


def test_same_actor_is_ignored_for_5_s_after_the_last_collision(kit):
    # hit vehicle 7 at t=0, drive far away (spot forgotten), hit it again at 4.9 s and 5.1 s
    def script():
        for k in range(0, 121):  # 0 .. 6 s, 20 Hz, 1 m per tick
            t = k / 20
            hit = [_hit(7)] if k in (0, 98, 102) else []
            yield t, float(k), hit

    for thresholds in (LB1, LB2):
        events = _run(kit, thresholds, list(script()))
        assert [e.t for e in events] == [0.0, 102 / 20]


def test_radius_around_the_remembered_location(kit):
    # vehicle 1 at x=0, then vehicle 2 while the ego is 2.5 m or 4 m farther (0.5 s later)
    for dx, lb1_count, lb2_count in ((2.5, 1, 1), (4.0, 2, 1)):
        script = [(0.0, 0.0, [_hit(1)]), (0.5, dx, [_hit(2)])]
        assert len(_run(kit, LB1, script)) == lb1_count  # LB1: 3 m, 2-D
        assert len(_run(kit, LB2, script)) == lb2_count  # LB2: 5 m, 3-D


def test_lb2_ignores_collisions_of_a_standing_ego(kit):
    script = [(0.0, 0.0, [_hit(3, ego_speed=0.05)])]
    assert len(_run(kit, LB1, script)) == 1
    assert len(_run(kit, LB2, script)) == 0


def test_lb1_scraping_a_wall_counts_every_3_5_m(kit):
    # map geometry never sets the last id in LB1: along a wall, contact every tick, 0.5 m
    # per tick: counted at x=0, at x=3.5 (> 3 m from the spot at 0), at x=7.0
    script = [(k / 20, 0.5 * k, [_hit(WALL, ActorKind.LAYOUT)]) for k in range(21)]
    events = _run(kit, LB1, script)
    assert [e.location[0] for e in events] == [0.0, 3.5, 7.0]
    assert all(e.kind is EventKind.COLLISION_LAYOUT for e in events)
    # a profile whose static contacts set the last id counts the scrape once
    sticky = dataclasses.replace(LB1, static_sets_last_id=True)
    assert len(_run(kit, sticky, script)) == 1


def test_a_parked_car_is_an_actor_and_keeps_its_id(kit):
    parked = kit.make_actors([0.0], cls=ActorClass.PARKED)  # id 100
    script = [(k / 20, 0.5 * k, [_hit(100, ActorKind.LAYOUT)]) for k in range(21)]
    events = _run(kit, LB1, script, actors=parked)
    assert len(events) == 1 and events[0].kind is EventKind.COLLISION_LAYOUT


def test_lb1_forgets_a_location_once_more_than_5_m_away(kit):
    # wall hit at x=0; coming back to x=2 after 6 m away counts again; staying near does not
    away = [(0.0, 0.0, [_hit(WALL, ActorKind.LAYOUT)]), (0.05, 6.0, []),
            (0.1, 2.0, [_hit(WALL, ActorKind.LAYOUT)])]
    near = [(0.0, 0.0, [_hit(WALL, ActorKind.LAYOUT)]), (0.05, 4.5, []),
            (0.1, 2.0, [_hit(WALL, ActorKind.LAYOUT)])]
    assert len(_run(kit, LB1, away)) == 2
    assert len(_run(kit, LB1, near)) == 1


def test_pedestrian_collision_kind(kit):
    events = _run(kit, LB2, [(1.0, 3.0, [_hit(42, ActorKind.PEDESTRIAN)])])
    assert [(e.kind, e.other_class, e.other_id) for e in events] == [
        (EventKind.COLLISION_PEDESTRIAN, ActorKind.PEDESTRIAN, 42)
    ]


def test_lb2_forgets_the_last_spot_once_the_ego_is_5_m_away(kit):
    # LB2 CollisionTest.update() clears _collision_location beyond COLLISION_RADIUS = 5:
    # hit 1 at x=0, drive to x=6 (spot forgotten), come back to x=4 and hit 2 there.
    script = [(0.0, 0.0, [_hit(1)]), (0.5, 6.0, []), (1.0, 4.0, [_hit(2)])]
    assert len(_run(kit, LB2, script)) == 2
    # without leaving the radius, the second hit is suppressed
    assert len(_run(kit, LB2, [(0.0, 0.0, [_hit(1)]), (1.0, 4.0, [_hit(2)])])) == 1


def test_map_geometry_never_sets_the_last_id_in_either_profile(kit):
    # ``if event.other_actor.id != 0`` guards _collision_id in LB1 and LB2: after a wall hit,
    # a far-away hit of the same wall 1 s later counts again.
    wall = [_hit(WALL, ActorKind.LAYOUT)]
    script = [(0.0, 0.0, wall), (1.0, 20.0, wall)]
    for thresholds in (LB1, LB2):
        assert len(_run(kit, thresholds, script)) == 2
