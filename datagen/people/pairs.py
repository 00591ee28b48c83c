"""People with people: a partner who joins someone already standing, with a hand on their
shoulder, holding their hand, an adult's hand held by a child, a handshake, an arm round their
shoulders (a side hug, :mod:`~datagen.people.hugs`), in conversation or side by side; and the arm bent until a hand touches a surface (also used for hands on a table).

A handshake bends the arm of the person already placed too: its look is the one it was built
from (``PlacedPerson.look``; where placement did not record it, drawn again from its own node,
the sibling of the partner's: :func:`~datagen.people.person.sample_look` draws from named
streams only, so it comes out as it was placed) and its motion rebuilt from its pose record; a
person whose joints do not come out again to 5 mm is not re-posed. Every partner returned
carries its look.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from datagen.humans import BodyModel
from datagen.people import interactions as ia
from datagen.people import motions
from datagen.people.collide import (
    PERSON_CLEARANCE,
    DressOnFit,
    Obstacle,
    PlacedPerson,
    as_placed,
    collision,
)
from datagen.people.hugs import side_hug, sole_lift
from datagen.people.interactions import hang_arm, shoulder_top
from datagen.people.person import (
    BareBody,
    Look,
    build_local_person,
    dress_body,
    pose_body,
    sample_look,
)
from datagen.people.retarget import Motion
from datagen.people.standing import activity_of, partner_pose, upright
from datagen.seeds import Seeds
from datagen.spec import PersonSpec, RoomSpec

PAIR_TRIES = 3  # partner poses tried per person joined
POSES_PER_PARTNER = 6  # partner poses tried in all, over every person and kind: failures cost


@dataclasses.dataclass
class _Budget:
    """How many more partner poses one partner may try (each is dressed, ~0.6 s)."""

    left: int = POSES_PER_PARTNER

    def take(self) -> bool:
        self.left -= 1
        return self.left >= 0
# Every kind a recipe's persons.pair_kinds may weight; those with a touch record it in both
# people's contacts.
PAIR_KINDS = ("hand_on_shoulder", "holding_hands", "holding_child_hand", "handshake",
              "side_hug", "conversation", "side_by_side")
HANDSHAKE_DISTANCE_M = (0.75, 0.9)  # between the two pelvises
CHILD_GAP_M = (0.5, 0.62)  # a child beside the adult whose hand it holds
SEATED_BEHIND_M = 0.35  # a partner's hand on a seated person's shoulder: up to this far back
REPOSE_TOLERANCE_M = 0.005  # a rebuilt pose's joints off the placed ones by at most this


def try_partner(rng: np.random.Generator, poses: Seeds, body: BodyModel, look: Look,
                 room: RoomSpec, obstacles: list[Obstacle], placed: list[PlacedPerson], pid: int,
                 cfg, clearance: float, kind: str | None = None) -> PlacedPerson | None:
    """A person who joins one already placed: beside them with a hand on their shoulder or
    holding their hand (the near arm let hang, then bent by
    :func:`~datagen.people.interactions.reach`, then moved in 5 mm steps until the hand
    touches: a gap under 1 cm and nothing deeper than 1 cm inside the other, mesh-level; a
    standing person's hand that does not hang is let hang first); a child holding an adult's
    hand (the partner's look is a child's: its own if it is one, else drawn from its "child"
    node); shaking hands (:func:`handshake`); an arm round their shoulders
    (:func:`~datagen.people.hugs.side_hug`); facing them in conversation (0.8-1.3 m), or side
    by side. For the touch kinds up to :data:`ANCHOR_TRIES` people the kind allows are
    tried, in an order drawn from ``rng`` (one for the others), and at most
    :data:`POSES_PER_PARTNER` partner poses in all; where a touch kind finds none, an adult partner tries the other touch kinds
    of :data:`FALLBACK_KINDS` the recipe weights. ``kind`` and ``look``: as :func:`pair_kind`
    and :func:`partner_look` gave them; when ``kind`` is None both are drawn here (from ``rng``
    and ``poses``). The partner returned carries the look it was built from
    (``PlacedPerson.look``)."""
    if kind is None:
        kind = pair_kind(rng, cfg)
        look = partner_look(kind, look, poses, body, cfg)
    if kind is None:
        return None
    kinds = [kind]
    if kind in TOUCH_KINDS and look.phenotype.group != "child":
        kinds += [k for k in FALLBACK_KINDS if k != kind and cfg.pair_kinds.get(k, 0.0) > 0]
    budget = _Budget()
    # Every anchor and kind that _beside tries draws the partner's attempt-th pose from the
    # same stream: the bare bodies are built once (the same bodies, a prior pose's balancing
    # and a skinning each saved).
    bare_bodies: dict[int, BareBody] = {}
    for k in kinds:
        anchors = [p for p in placed if can_anchor(k, p.spec)]
        if k == "holding_child_hand":  # an adult's hand hangs above a child's: the child reaches up
            anchors = [p for p in anchors if p.spec.body.get("group") != "child"]
        tries = ANCHOR_TRIES if k in TOUCH_KINDS else 1  # talking and walking: as drawn
        for i in rng.permutation(len(anchors))[:tries]:
            anchor = anchors[int(i)]
            others = [p for p in placed if p is not anchor]
            if k == "handshake":
                found = handshake(rng, poses, body, look, room, obstacles, anchor, others, pid,
                                  cfg, clearance, budget)
            elif k == "side_hug":
                found = side_hug(rng, poses, body, look, room, obstacles, anchor, others, pid,
                                 cfg, clearance, budget)
            else:
                found = _beside(rng, poses, body, look, k, room, obstacles, placed, anchor,
                                others, pid, cfg, clearance, budget, bare_bodies)
            if found is not None:
                return _with_look(found, look)
    return None


ANCHOR_TRIES = 3  # people a partner tries to join, per kind
# Pair kinds with a touch; an adult partner whose kind finds no one tries these too.
TOUCH_KINDS = ("hand_on_shoulder", "holding_hands", "holding_child_hand", "handshake",
               "side_hug")
FALLBACK_KINDS = ("hand_on_shoulder", "holding_hands")


# Who a partner may join, per kind: people whose hands hang for the hand kinds, anyone upright
# or seated for a hand on the shoulder (from beside or behind the seat), anyone standing to talk.
ANCHOR_ACTIVITIES = {
    "hand_on_shoulder": ("standing", "walking", "sitting", "leaning", "reaching", "waving"),
    "holding_hands": ("standing", "walking"), "holding_child_hand": ("standing", "walking"),
    "handshake": ("standing",), "side_hug": ("standing", "walking"),
    "conversation": ("standing", "walking", "leaning"),
    "side_by_side": ("standing", "walking")}


def can_anchor(kind: str, person: PersonSpec) -> bool:
    """Whether a partner may join ``person`` in a pair of ``kind``: an activity of
    :data:`ANCHOR_ACTIVITIES`, no touch with another person yet, and for all but a hand on a
    seated person's shoulder no seat; a person who is shaken hands with (re-posed where it
    stands) touches nothing at all yet."""
    if person.activity not in ANCHOR_ACTIVITIES.get(kind, ()):
        return False
    if any("kind" in c for c in person.contacts):
        return False
    if kind == "handshake" and person.contacts:
        return False
    return not person.seat or (kind == "hand_on_shoulder" and person.activity == "sitting")


HANGING_M = (0.15, 0.3)  # a hanging hand: the wrist at most this above and across from its hip


def hand_hangs(person: PersonSpec, side: str) -> bool:
    """Whether ``person``'s ``side`` hand hangs by its hip (:data:`HANGING_M`), where a
    partner beside it can take it."""
    return joints_hang(person.joints3d, side)


def joints_hang(joints: np.ndarray, side: str) -> bool:
    """:func:`hand_hangs` of the COCO-23 ``joints`` (23, 3) in any frame turned about and moved
    along z from the world's (a person's local frame): it reads the wrist against the hip."""
    joints = np.asarray(joints, float)
    wrist, hip = joints[ia.WRIST[side]], joints[11 if side == "left" else 12]
    return bool(wrist[2] < hip[2] + HANGING_M[0]
                and np.linalg.norm((wrist - hip)[:2]) < HANGING_M[1])


def side_free(kind: str, person: PersonSpec, side: str) -> bool:
    """Whether a partner beside ``person`` on its ``side`` can touch it there: a hand that
    hangs (:func:`hand_hangs`) for the hand kinds, a shoulder top (:func:`shoulder_top`) for
    a hand on the shoulder."""
    if kind == "hand_on_shoulder":
        return shoulder_top(person, side) is not None
    return hand_hangs(person, side)


def pair_kind(rng: np.random.Generator, cfg) -> str | None:
    """The pair kind a partner tries, drawn by ``cfg.pair_kinds``; None when none is weighted."""
    names = sorted(k for k, v in cfg.pair_kinds.items() if v > 0)
    if not names:
        return None
    w = np.array([cfg.pair_kinds[k] for k in names])
    return names[int(rng.choice(len(names), p=w / w.sum()))]


def touch_kind(rng: np.random.Generator, cfg) -> str | None:
    """A pair kind with a touch (:data:`TOUCH_KINDS`), drawn by ``cfg.pair_kinds``; None when
    the recipe weights none."""
    names = [k for k in TOUCH_KINDS if cfg.pair_kinds.get(k, 0.0) > 0]
    if not names:
        return None
    w = np.array([cfg.pair_kinds[k] for k in names])
    return names[int(rng.choice(len(names), p=w / w.sum()))]


def partner_look(kind: str | None, look: Look, poses: Seeds, body: BodyModel, cfg) -> Look:
    """The look of a person who tries a pair of ``kind``: its own ``look``, or for a child
    holding an adult's hand a child's (its own when it is one, else drawn from its pose node's
    "child" stream). Drawn before any pose is tried, so whether the pair comes about (which
    poses decide) does not change the look."""
    if kind != "holding_child_hand" or look.phenotype.group == "child":
        return look
    return sample_look(poses.child("child"), body, dataclasses.replace(cfg, age_mix={"child": 1.0}))


def _with_look(person: PlacedPerson | None, look: Look) -> PlacedPerson | None:
    if person is not None and person.look is None:
        person.look = look
    return person


def _beside(rng: np.random.Generator, poses: Seeds, body: BodyModel, look: Look, kind: str,
            room: RoomSpec, obstacles: list[Obstacle], placed: list[PlacedPerson],
            anchor: PlacedPerson, others: list[PlacedPerson], pid: int, cfg,
            clearance: float, budget: _Budget | None = None,
            bare_bodies: dict[int, BareBody] | None = None) -> PlacedPerson | None:
    """The partner beside or facing ``anchor`` for every kind but the handshake (see
    :func:`try_partner`), trying poses while ``budget`` lasts (the bare body of each attempt
    kept in ``bare_bodies`` by attempt, read-only, for the next anchor or kind). For the hand kinds a standing ``anchor`` whose hand on the side
    tried does not hang is rebuilt with that arm hanging (:func:`hang_arm`; its record in
    ``placed`` replaced only when the touch comes about)."""
    b = anchor.spec
    facing_b = np.array([np.cos(b.yaw), np.sin(b.yaw)])
    left_of_b = np.array([-facing_b[1], facing_b[0]])
    grid = room.free_floor
    touch = kind not in ("conversation", "side_by_side")
    sides = [1.0, -1.0] if rng.random() < 0.5 else [-1.0, 1.0]  # partner on b's left or right
    if touch:  # a side whose hand hangs (or can be let hang) or whose shoulder is free
        sides = [s for s in sides if side_free(kind, b, "left" if s > 0 else "right")
                 or _can_hang(kind, b)]
        if not sides:
            return None
    hung: dict[str, tuple[PlacedPerson, Look] | None] = {}
    budget = budget or _Budget()
    # Beside a walker, the partner walks too (a partner standing still beside a walker's stride
    # read as a dance step); its bodies are its own, not the standing ones of the other kinds.
    walking = kind == "side_by_side" and b.activity == "walking"
    for attempt in range(PAIR_TRIES):
        if not budget.take():
            return None
        if kind == "conversation":
            dist = float(rng.uniform(0.8, 1.3))
            ang = float(rng.uniform(-0.5, 0.5))
            direction = facing_b * np.cos(ang) + left_of_b * np.sin(ang)
            xy = np.asarray(b.position) + dist * direction
            yaw = float(np.arctan2(-direction[1], -direction[0]) + rng.normal(0.0, 0.15))
        else:
            side_sign = sides[attempt % len(sides)]
            gap = float(rng.uniform(*{"side_by_side": (0.65, 0.9),
                                      "holding_child_hand": CHILD_GAP_M}.get(kind, (0.55, 0.7))))
            xy = np.asarray(b.position) + side_sign * gap * left_of_b
            if b.activity == "sitting":  # beside the seat or behind its side
                xy = xy - float(rng.uniform(0.0, SEATED_BEHIND_M)) * facing_b
            yaw = float(b.yaw + rng.normal(0.0, 0.1))
        # A spot whose centre is off the free floor (a seat, furniture, a wall beside the
        # other: over half the spots tried) is given up before a pose is drawn and balanced
        # for it (~0.1 s): a partner's feet stand round its centre.
        if not grid.free_at(xy[None])[0]:
            continue
        # Then the bare body: where it cannot stand, the dressed partner cannot either. A
        # partner stands (recorded so below): not a bending or crouching prior draw.
        bare = bare_bodies.get(attempt) if bare_bodies is not None and not walking else None
        if bare is None:
            bare = pose_body(body, look, partner_pose(
                poses.rng("walk beside" if walking else "pair", attempt), body, look, cfg,
                walking), loose_ok=True)
            if bare_bodies is not None and not walking:
                bare_bodies[attempt] = bare
        person = DressOnFit(body, bare)
        if not touch:
            cand = person.fit(_partner_at, pid, xy, yaw, grid, room, obstacles, placed,
                              clearance, True)
            if cand is None:
                continue
            cand.spec.activity = "walking" if activity_of(person.bare.local.motion) == \
                "walking" else "standing"
            return cand
        # A touch kind goes on with the bare body: only a reach that touches is dressed.
        local = person.bare.local
        if _partner_at(local, pid, xy, yaw, grid, room, obstacles, placed, clearance,
                       False) is None:
            continue
        # The arm nearer b reaches b's near shoulder top or b's near hand.
        side_a = "right" if side_sign > 0 else "left"  # b is to the partner's right when left of b
        b_side = "left" if side_sign > 0 else "right"
        held, held_look = anchor, None
        if not side_free(kind, b, b_side):
            if b_side not in hung:
                hung[b_side] = _hung(body, poses, pid, anchor, b_side, rng, room, obstacles,
                                     others, cfg, clearance)
            if hung[b_side] is None:
                continue
            held, held_look = hung[b_side]
        xy = _legs_clear(local, pid, xy, yaw, side_sign * left_of_b, held, grid,
                         BARE_LEGS_MARGIN_M)
        if xy is None:
            continue
        cand = _reach_beside(body, look, local, kind, xy, yaw, side_a, b_side, held, pid, rng,
                             room, obstacles, others, clearance)
        if cand is None:
            continue
        hb = held.spec
        part = "shoulder" if kind == "hand_on_shoulder" else f"{b_side}_hand"
        cand.spec.contacts = [{"with": hb.id, "part": f"{side_a}_hand", "kind": kind}]
        hb.contacts = [*hb.contacts, {"with": pid, "part": part, "kind": kind}]
        if held is not anchor:
            _replace(anchor, held)
            anchor.look = held_look
        return cand
    return None


def _partner_at(local, pid: int, xy: np.ndarray, yaw: float, grid, room: RoomSpec,
                obstacles: list[Obstacle], placed: list[PlacedPerson], clearance: float,
                collides: bool) -> PlacedPerson | None:
    """``local`` standing at ``xy`` facing ``yaw`` when its low vertices (< 12 cm) are on free
    floor and, if ``collides``, it collides with nothing; else None."""
    cand = as_placed(local.placed(pid, (float(xy[0]), float(xy[1])), yaw))
    if not grid.free_at(cand.points[cand.points[:, 2] < 0.12][::5, :2]).all():
        return None
    if collides and collision(cand.points, room, obstacles, placed, clearance) is not None:
        return None
    return cand


STEP_OUT_M = (0.0, 0.06, 0.12)  # a partner whose legs come too near steps out this far
BARE_LEGS_MARGIN_M = 0.015  # a bare partner's legs keep this more: its trousers or skirt go on
BARE_SLACK_M = 0.005  # a bare reach is kept for dressing where it touches to within this
RELIFT_M = 0.02  # a dressed reach too deep is redone ending this much farther out ...
RELIFT_SLACK_M = 0.005  # ... unless it went deeper than that plus this (and 1 cm) at every spot


def _legs_clear(local, pid: int, xy: np.ndarray, yaw: float, out: np.ndarray,
                held: PlacedPerson, grid, margin: float = 0.0) -> np.ndarray | None:
    """Where the partner ``local`` beside ``held`` stands so that below its hips it keeps
    :data:`~datagen.people.collide.PERSON_CLEARANCE` plus ``margin`` from ``held`` (a wide
    stance or a step can put a foot by the other's): ``xy`` (2,) moved along ``out`` (2,) unit, away from
    ``held``, by the first of :data:`STEP_OUT_M` that does, on free floor; None when none does."""
    for step in STEP_OUT_M:
        pxy = np.asarray(xy) + step * out
        spec = local.placed(pid, (float(pxy[0]), float(pxy[1])), yaw)
        points = np.concatenate([m.vertices for m in spec.meshes]).astype(float)
        legs = points[points[:, 2] < np.asarray(spec.joints3d)[11:13, 2].min()]
        if np.isfinite(held.kdtree().query(
                legs, distance_upper_bound=PERSON_CLEARANCE + margin)[0]).any():
            continue
        if not grid.free_at(points[points[:, 2] < 0.12][::5, :2]).all():
            return None
        return pxy
    return None


def _reach_beside(body: BodyModel, look: Look, local, kind: str, xy: np.ndarray, yaw: float,
                  side_a: str, b_side: str, held: PlacedPerson, pid: int,
                  rng: np.random.Generator, room: RoomSpec, obstacles: list[Obstacle],
                  others: list[PlacedPerson], clearance: float) -> PlacedPerson | None:
    """The partner ``local`` (bare) at ``xy``, ``yaw`` with its ``side_a`` arm let hang, then
    bent until its hand touches ``held``'s ``b_side`` shoulder top or hand; the bare body in
    that pose is tried first (standing as high as its soles will put it,
    :func:`~datagen.people.hugs.sole_lift`) and dressed only where it touches
    (:func:`_dressed_touch`); None when it does not come about."""
    b = held.spec
    if kind == "hand_on_shoulder":
        top = shoulder_top(b, b_side)
        if top is None:
            return None
        target_world = top + np.array([0.0, 0.0, 0.025])
        approach_world = np.array([0.0, 0.0, 1.0])  # the palm comes down on the shoulder
    else:
        towards = np.r_[np.asarray(xy) - np.asarray(b.position), 0.0]
        approach_world = towards / np.linalg.norm(towards)  # palm to palm, from the side
        target_world = ia.palm_centre(b.joints3d, b_side) + 0.03 * approach_world
    theta = yaw + np.pi / 2
    rot = np.array([[np.cos(theta), -np.sin(theta), 0.0], [np.sin(theta), np.cos(theta), 0.0],
                    [0.0, 0.0, 1.0]])
    target_local = rot.T @ (target_world - np.array([xy[0], xy[1], 0.0]))
    poser = motions.BodyPoser(body, look.phenotype.values)
    sole = sole_lift(look)  # the dressed partner stands this much higher than the bare one
    offset = local.joints[11] - poser(local.motion)[0][11] + np.array([0.0, 0.0, sole])
    # The reach starts from a hanging arm: a gesture's arm (raised, behind the back) sends the
    # least squares into a far corner of the joint limits.
    start = hang_arm(local.motion, side_a, rng)
    b_surface = ia.Surface(b)  # one for every reach and spot tried by this anchor
    # Where the dressed hand goes deeper than the bare one did (the other's hair or collar
    # under it), the reach again ends RELIFT_M farther out along the approach.
    for lift in (0.0, RELIFT_M):
        motion = reach_to_touch(start, side_a, target_local + lift * (rot.T @ approach_world),
                                rot.T @ approach_world, poser, offset, rot,
                                np.array([xy[0], xy[1], 0.0]), b_surface,
                                flat=kind == "hand_on_shoulder")
        if motion is None:
            return None
        if local.hand_pose != "motion":  # the look's fingers (recorded by name), not a clip's
            motion = dataclasses.replace(motion, hands=None)
        reached = pose_body(body, look, motion, loose_ok=True)
        if _dressed_touch(reached.local, pid, xy, yaw, held, side_a, room, obstacles, others,
                          clearance, sole, BARE_SLACK_M, b_surface) is None:
            continue
        depths: list[float] = []
        cand = _dressed_touch(dress_body(body, reached), pid, xy, yaw, held, side_a, room,
                              obstacles, others, clearance, b_surface=b_surface, depths=depths)
        if cand is not None:
            cand.spec.activity = "standing"
            return cand
        if depths and min(depths) > ia.MAX_DEPTH_M + RELIFT_M + RELIFT_SLACK_M:
            return None  # clothes this deep in each other: a reach RELIFT_M out stays too deep
    return None


def _can_hang(kind: str, person: PersonSpec) -> bool:
    """Whether ``person``'s arm may be let hang for a pair of ``kind``: the hand kinds, a
    person standing where it is (walking or standing, no seat)."""
    return (kind in ("holding_hands", "holding_child_hand")
            and person.activity in ("standing", "walking") and not person.seat)


def _hung(body: BodyModel, poses: Seeds, pid: int, anchor: PlacedPerson, side: str,
          rng: np.random.Generator, room: RoomSpec, obstacles: list[Obstacle],
          others: list[PlacedPerson], cfg, clearance: float) -> tuple[PlacedPerson, Look] | None:
    """``anchor`` rebuilt where it stands with its ``side`` arm hanging (:func:`hang_arm`) and
    the look it was built from, clear of the room, its furniture and ``others``; None when its
    pose record does not rebuild it or the hanging arm collides."""
    b = anchor.spec
    anchor_look = anchor.look if anchor.look is not None else _placed_look(poses, pid, b, body,
                                                                          cfg)
    if anchor_look is None:
        return None
    posing = _posing_of(body, anchor_look, b)
    if posing is None:
        return None
    motion = hang_arm(posing.motion, side, rng)
    # The hang is read on the bare body's joints (the dressed person's up to a rigid move):
    # an arm that does not hang is not dressed.
    bare = pose_body(body, anchor_look, motion)
    if not joints_hang(bare.local.joints, side):
        return None
    rebuilt = as_placed(_rebuilt(body, anchor_look, motion, b, bare))
    if collision(rebuilt.points, room, obstacles, others, clearance) is not None:
        return None
    rebuilt.look = anchor_look
    return rebuilt, anchor_look


FAR_FROM_WRIST_M = 0.45  # beyond this from the touching wrist, a partner keeps the clearance


def _dressed_touch(reached, pid: int, xy: np.ndarray, yaw: float, anchor: PlacedPerson,
                   side: str, room: RoomSpec, obstacles: list[Obstacle],
                   others: list[PlacedPerson], clearance: float, z: float = 0.0,
                   slack: float = 0.0, b_surface: ia.Surface | None = None,
                   depths: list[float] | None = None) -> PlacedPerson | None:
    """The dressed partner ``reached`` at ``xy``, then up to 2 cm closer to ``anchor`` in 5 mm
    steps, or where its clothes go deeper than 1 cm up to 1.5 cm farther, at the first spot its
    ``side`` hand touches ``anchor`` (a gap under 1 cm, nothing of either deeper than 1 cm in
    the other), everything farther than :data:`FAR_FROM_WRIST_M` from that wrist keeps
    :data:`~datagen.people.collide.PERSON_CLEARANCE` from it, and it stands ``clearance`` clear
    of ``others`` and clear of the room and its furniture. ``z``: how high it stands (a bare
    body: as high as its soles will put it); ``slack``: the touch and depth tests are that much
    looser (a bare body kept for dressing); ``b_surface``: ``anchor``'s surface
    (:class:`~datagen.people.interactions.Surface`) when the caller has it; ``depths``: a list
    that gets the deepest penetration found at every spot tried."""
    b = anchor.spec
    grid = room.free_floor
    toward = np.asarray(b.position) - np.asarray(xy)
    toward = toward / np.linalg.norm(toward)
    deeper = False
    for step in (0.0, 0.005, 0.01, 0.015, 0.02, -0.005, -0.01, -0.015):
        if step > 0.0 and deeper:
            continue
        pxy = np.asarray(xy) + step * toward
        cand = as_placed(reached.placed(pid, (float(pxy[0]), float(pxy[1])), yaw, z=z))
        gap, deepest = ia.contact(cand.spec, b, side, b_surface)
        if depths is not None:
            depths.append(deepest)
        if deepest > ia.MAX_DEPTH_M + slack:
            deeper = deeper or step >= 0.0
            continue
        if gap > ia.CONTACT_M + slack:
            if step < 0.0:
                return None
            continue
        wrist = np.asarray(cand.spec.joints3d[ia.WRIST[side]], float)
        far = cand.points[np.linalg.norm(cand.points - wrist, axis=1) > FAR_FROM_WRIST_M]
        if np.isfinite(anchor.kdtree().query(far, distance_upper_bound=PERSON_CLEARANCE)[0]).any():
            continue
        if not grid.free_at(cand.points[cand.points[:, 2] < 0.12][::5, :2]).all():
            return None
        if collision(cand.points, room, obstacles, others, clearance) is not None:
            return None
        return cand
    return None


def reach_to_touch(motion, side: str, target_local: np.ndarray, approach: np.ndarray, poser,
                    offset: np.ndarray, rot: np.ndarray, shift: np.ndarray,
                    other, flat: bool = False) -> object | None:
    """The arm bent to the target from the ``approach`` side (a unit vector, local frame): the
    palm aimed 6 cm out along it (and, when ``flat``, turned to face the target), then closer
    in 1 cm steps while the bare hand stays out of ``other`` (an interactions.Surface), until
    it touches (gap under 1 cm); None when it never does."""
    current = motion
    for out in np.arange(0.06, -0.021, -0.01):
        current, miss = ia.reach(current, side, target_local + out * approach,
                                 poser, offset, max_evals=30, tolerance=ia.REACH_TOLERANCE)
        if miss > 0.04:
            return None
        if flat and out == 0.06:  # a flat hand on the target, not its edge
            current, _ = ia.turn_palm(current, side, -approach, poser)
        joints, verts = poser(current)
        world = (verts + offset) @ rot.T + shift
        wj = (joints + offset) @ rot.T + shift
        axis = wj[ia.WRIST[side]] - wj[ia.ELBOW[side]]
        rel = world - wj[ia.WRIST[side]]
        hand = world[(rel @ axis > -0.01 * np.linalg.norm(axis))
                     & (np.linalg.norm(rel, axis=1) < 0.15)]
        if other.depth(world).max(initial=0.0) > ia.MAX_DEPTH_M:
            return None
        if other.distance(hand).min() <= ia.CONTACT_M:
            return current
    return None



def handshake(rng: np.random.Generator, poses: Seeds, body: BodyModel, look: Look,
              room: RoomSpec, obstacles: list[Obstacle], anchor: PlacedPerson,
              others: list[PlacedPerson], pid: int, cfg, clearance: float,
              budget: _Budget | None = None) -> PlacedPerson | None:
    """The partner stands in front of ``anchor`` (0.75-0.9 m, within 20 degrees of its facing),
    facing it, and both right hands meet palm to palm (:func:`~datagen.people.interactions.
    shake_hands`), the right hands gripping ("holding" fingers). ``anchor`` is rebuilt with
    its arm bent (its record in ``placed`` replaced); both must stay clear of the room, its
    furniture and ``others``, and touch each other (< 1 cm, nothing deeper than 1 cm). Poses
    are tried while ``budget`` lasts."""
    b = anchor.spec
    if b.activity != "standing":
        return None
    # The look ``anchor`` was built from; drawn again from its own node where placement did not
    # record it.
    anchor_look = anchor.look if anchor.look is not None else _placed_look(poses, pid, b, body,
                                                                          cfg)
    if anchor_look is None:
        return None
    anchor_look, look = ia.gripping(anchor_look), ia.gripping(look)
    facing_b = np.array([np.cos(b.yaw), np.sin(b.yaw)])
    grid = room.free_floor
    budget = budget or _Budget()
    for attempt in range(PAIR_TRIES):
        if not budget.take():
            return None
        ang = float(rng.uniform(-0.35, 0.35))
        direction = np.array([facing_b[0] * np.cos(ang) - facing_b[1] * np.sin(ang),
                              facing_b[0] * np.sin(ang) + facing_b[1] * np.cos(ang)])
        xy = np.asarray(b.position) + float(rng.uniform(*HANDSHAKE_DISTANCE_M)) * direction
        yaw = float(np.arctan2(-direction[1], -direction[0]) + rng.normal(0.0, 0.1))
        if not grid.free_at(xy[None])[0]:
            continue  # as beside someone (_beside): no pose is drawn for a spot off the floor
        # The bare body first, as high as its soles will put it: dressed only once it shakes.
        local = pose_body(body, look, partner_pose(poses.rng("pair", attempt), body, look,
                                                   cfg)).local
        sole = sole_lift(look)
        cand = as_placed(local.placed(pid, (float(xy[0]), float(xy[1])), yaw, z=sole))
        if not grid.free_at(cand.points[cand.points[:, 2] < 0.12 + sole][::5, :2]).all():
            continue
        if collision(cand.points, room, obstacles, others, clearance) is not None:
            continue
        mover = ia.Posing.of_local(body, local, xy, yaw)
        mover.shift = mover.shift + np.array([0.0, 0.0, sole])
        held = _posing_of(body, anchor_look, b)
        if held is None:
            return None
        held.motion = upright(held.motion, held.poser, relean=False)
        if not ia.shake_hands(mover, held):
            continue
        if not _bare_shake(body, look, anchor_look, mover.motion, held.motion, pid, xy, yaw,
                           b, room, obstacles, others, clearance):
            continue  # the dressed pair would not shake either: neither is dressed (~1 s)
        partner = as_placed(build_local_person(body, look, mover.motion).placed(
            pid, (float(xy[0]), float(xy[1])), yaw))
        rebuilt = as_placed(_rebuilt(body, anchor_look, held.motion, b))
        gap, deepest = ia.contact(partner.spec, rebuilt.spec, "right")
        if gap > ia.CONTACT_M or deepest > ia.MAX_DEPTH_M:
            continue
        if any(collision(p.points, room, obstacles, others, clearance) is not None
               for p in (partner, rebuilt)):
            continue
        partner.spec.activity = "standing"
        partner.spec.contacts = [{"with": b.id, "part": "right_hand", "kind": "handshake"}]
        rebuilt.spec.contacts = [{"with": pid, "part": "right_hand", "kind": "handshake"}]
        _replace(anchor, rebuilt)
        anchor.look, partner.look = anchor_look, look  # both gripping now
        return partner
    return None


def _bare_shake(body: BodyModel, look: Look, anchor_look: Look, motion: Motion,
                anchor_motion: Motion, pid: int, xy: np.ndarray, yaw: float, b: PersonSpec,
                room: RoomSpec, obstacles: list[Obstacle], others: list[PlacedPerson],
                clearance: float) -> bool:
    """Whether the bare partner in ``motion`` at ``xy``, ``yaw`` and the bare anchor ``b`` in
    ``anchor_motion``, each as high as its soles will put it, shake hands to within
    :data:`BARE_SLACK_M` (:func:`~datagen.people.interactions.contact`) and stand clear of the
    room, its furniture and ``others``: bare skin lies inside the clothes, so a pair that fails
    bare fails dressed too."""
    partner = as_placed(pose_body(body, look, motion).local.placed(
        pid, (float(xy[0]), float(xy[1])), yaw, z=sole_lift(look)))
    anchor = as_placed(pose_body(body, anchor_look, anchor_motion).local.placed(
        b.id, b.position, b.yaw, z=sole_lift(anchor_look)))
    gap, deepest = ia.contact(partner.spec, anchor.spec, "right")
    if gap > ia.CONTACT_M + BARE_SLACK_M or deepest > ia.MAX_DEPTH_M + BARE_SLACK_M:
        return False
    return all(collision(p.points, room, obstacles, others, clearance) is None
               for p in (partner, anchor))


def _placed_look(poses: Seeds, pid: int, spec: PersonSpec, body: BodyModel, cfg) -> Look | None:
    """The look of the placed person ``spec``, drawn again from its own node: the sibling of
    person ``pid``'s, whose "pose" node is ``poses``. None when it does not come out the same
    (a look drawn from another node, such as a child partner's)."""
    if poses.path[-3:] != ("person", pid, "pose"):
        return None
    look = sample_look(Seeds(poses.seed, poses.path[:-3]).child("person", spec.id), body, cfg)
    same = all(abs(look.phenotype.values[k] - v) < 1e-9 for k, v in spec.phenotype.items())
    return look if same else None


def _motion_of(spec: PersonSpec) -> Motion:
    """The one-frame motion a placed person was built from, out of its pose record."""
    aa = np.asarray(spec.pose["smpl_axis_angle"], dtype=float)
    hands = aa[None, 22:52] if spec.hand_pose == "motion" and len(aa) == 52 else None
    meta = {"frame": spec.pose["frame"]}
    if spec.pose.get("family") != "amass":
        meta["family"] = spec.pose["family"]
    return Motion(aa[None, :1].reshape(1, 3), aa[None, 1:22], np.zeros((1, 3)), 30.0, hands,
                  spec.pose["source"], meta)


def _posing_of(body: BodyModel, look: Look, spec: PersonSpec) -> ia.Posing | None:
    """A placed person ready to bend an arm; None when its pose record does not rebuild its
    joints (to :data:`REPOSE_TOLERANCE_M`)."""
    posing = ia.Posing.of_placed(body, look, _motion_of(spec), spec)
    joints, _ = posing.world()
    if np.abs(joints - spec.joints3d).max() > REPOSE_TOLERANCE_M:
        return None
    return posing


def _rebuilt(body: BodyModel, look: Look, motion: Motion, spec: PersonSpec,
             bare: BareBody | None = None) -> PersonSpec:
    """``spec`` built again in ``motion`` where it stands (standing people rest at z = 0);
    ``bare``: its bare body in ``motion`` (:func:`~datagen.people.person.pose_body`) when the
    caller has posed it."""
    if bare is None:
        bare = pose_body(body, look, motion)
    out = dress_body(body, bare).placed(spec.id, spec.position, spec.yaw)
    out.activity = spec.activity
    out.contacts = list(spec.contacts)
    return out


def _replace(placed: PlacedPerson, new: PlacedPerson) -> None:
    placed.spec, placed.points, placed.lo, placed.hi = new.spec, new.points, new.lo, new.hi
    placed.tree = None
