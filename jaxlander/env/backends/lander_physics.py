"""gymnasium 1.4 LunarLander-v3's Box2D world, rebuilt with prebuilt definitions and stepped in
bulk.

The worlds, bodies, fixtures and joints are created in the same order with the same values as
`gymnasium.envs.box2d.lunar_lander.LunarLander.reset`, and the engine impulses are computed with
the same floating-point operations in the same order as its `step` (discrete actions), so the
Box2D state is bit-identical for the same random draws. What is dropped is per-env Python
overhead: kwargs parsing of pybox2d's Create* helpers, the action-space assert, the per-step
state list, particles and rendering.
"""

from __future__ import annotations

import math

import Box2D
from Box2D.b2 import contactListener
from gymnasium.envs.box2d.lunar_lander import (
    FPS,
    INITIAL_RANDOM,
    LANDER_POLY,
    LEG_AWAY,
    LEG_DOWN,
    LEG_H,
    LEG_SPRING_TORQUE,
    LEG_W,
    MAIN_ENGINE_POWER,
    MAIN_ENGINE_Y_LOCATION,
    SCALE,
    SIDE_ENGINE_AWAY,
    SIDE_ENGINE_HEIGHT,
    SIDE_ENGINE_POWER,
    VIEWPORT_H,
    VIEWPORT_W,
)

W = VIEWPORT_W / SCALE
H = VIEWPORT_H / SCALE
CHUNKS = 11
CHUNK_X = [W / (CHUNKS - 1) * i for i in range(CHUNKS)]
HELIPAD_Y = H / 4
INITIAL_X = VIEWPORT_W / SCALE / 2
INITIAL_Y = VIEWPORT_H / SCALE
DT = 1.0 / FPS
RESET_DRAWS = CHUNKS + 1 + 2  # uniforms a reset takes from np_random before its first step
_MAIN_Y = MAIN_ENGINE_Y_LOCATION / SCALE


class Contacts(contactListener):
    """gymnasium's ContactDetector, keeping its flags on itself."""

    def __init__(self):
        contactListener.__init__(self)
        self.lander = None
        self.legs = ()
        self.game_over = False
        self.leg_contact = [False, False]

    def BeginContact(self, contact):  # noqa: N802 - Box2D's callback name
        if self.lander == contact.fixtureA.body or self.lander == contact.fixtureB.body:
            self.game_over = True
        for i in range(2):
            if self.legs[i] in [contact.fixtureA.body, contact.fixtureB.body]:
                self.leg_contact[i] = True

    def EndContact(self, contact):  # noqa: N802
        for i in range(2):
            if self.legs[i] in [contact.fixtureA.body, contact.fixtureB.body]:
                self.leg_contact[i] = False


def _fixture(shape, **fields) -> Box2D.b2FixtureDef:
    fd = Box2D.b2FixtureDef(shape=shape)
    for key, value in fields.items():
        setattr(fd, key, value)
    return fd


class Definitions:
    """The constant parts of a LunarLander world, built once and reused for every reset."""

    def __init__(self):
        self.moon = Box2D.b2BodyDef(type=Box2D.b2_staticBody)
        self.floor = Box2D.b2FixtureDef(shape=Box2D.b2EdgeShape(vertices=[(0, 0), (W, 0)]))
        self.edge_shape = Box2D.b2EdgeShape()
        self.edge = _fixture(self.edge_shape, density=0, friction=0.1)
        self.lander = Box2D.b2BodyDef(
            type=Box2D.b2_dynamicBody, position=(INITIAL_X, INITIAL_Y), angle=0.0
        )
        self.lander_fixture = _fixture(
            Box2D.b2PolygonShape(vertices=[(x / SCALE, y / SCALE) for x, y in LANDER_POLY]),
            density=5.0,
            friction=0.1,
            categoryBits=0x0010,
            maskBits=0x001,
            restitution=0.0,
        )
        self.legs, self.joints = [], []
        for i in [-1, +1]:
            self.legs.append(
                Box2D.b2BodyDef(
                    type=Box2D.b2_dynamicBody,
                    position=(INITIAL_X - i * LEG_AWAY / SCALE, INITIAL_Y),
                    angle=(i * 0.05),
                )
            )
            rjd = Box2D.b2RevoluteJointDef(
                localAnchorA=(0, 0),
                localAnchorB=(i * LEG_AWAY / SCALE, LEG_DOWN / SCALE),
                enableMotor=True,
                enableLimit=True,
                maxMotorTorque=LEG_SPRING_TORQUE,
                motorSpeed=+0.3 * i,
            )
            rjd.lowerAngle, rjd.upperAngle = ((+0.9 - 0.5), +0.9) if i == -1 else (-0.9, -0.9 + 0.5)
            self.joints.append(rjd)
        self.leg_fixture = _fixture(
            Box2D.b2PolygonShape(box=(LEG_W / SCALE, LEG_H / SCALE)),
            density=1.0,
            restitution=0.0,
            categoryBits=0x0020,
            maskBits=0x001,
        )


class Lander:
    """One sub-env's Box2D world (rebuilt on every reset, as gymnasium does since v3)."""

    __slots__ = ("world", "lander", "legs", "contacts")

    def __init__(self):
        self.world = None
        self.lander = None
        self.legs = ()
        self.contacts = None

    def build(self, defs: Definitions, gravity: float, draws: list[float]) -> None:
        """Rebuild the world; `draws` are the RESET_DRAWS uniform [0, 1) doubles of np_random."""
        if self.world is not None:  # gymnasium's _destroy
            self.world.contactListener = None
            for body in (self.world.bodies[0], self.lander, *self.legs):
                self.world.DestroyBody(body)
        world = self.world = Box2D.b2World(gravity=(0, gravity))
        contacts = self.contacts = Contacts()
        world.contactListener = contacts
        height = [(H / 2) * r for r in draws[: CHUNKS + 1]]  # == np_random.uniform(0, H/2, 12)
        for k in range(CHUNKS // 2 - 2, CHUNKS // 2 + 3):
            height[k] = HELIPAD_Y
        smooth_y = [0.33 * (height[i - 1] + height[i + 0] + height[i + 1]) for i in range(CHUNKS)]
        moon = world.CreateBody(defs.moon)
        moon.CreateFixture(defs.floor)
        for i in range(CHUNKS - 1):
            defs.edge_shape.vertices = [
                (CHUNK_X[i], smooth_y[i]),
                (CHUNK_X[i + 1], smooth_y[i + 1]),
            ]
            defs.edge.shape = defs.edge_shape
            moon.CreateFixture(defs.edge)
        lander = self.lander = world.CreateBody(defs.lander)
        lander.CreateFixture(defs.lander_fixture)
        fx = -INITIAL_RANDOM + (INITIAL_RANDOM - -INITIAL_RANDOM) * draws[CHUNKS + 1]
        fy = -INITIAL_RANDOM + (INITIAL_RANDOM - -INITIAL_RANDOM) * draws[CHUNKS + 2]
        lander.ApplyForceToCenter((fx, fy), True)
        legs = []
        for body_def, joint_def in zip(defs.legs, defs.joints):
            leg = world.CreateBody(body_def)
            leg.CreateFixture(defs.leg_fixture)
            joint_def.bodyA = lander
            joint_def.bodyB = leg
            joint_def.referenceAngle = (
                leg.angle - lander.angle
            )  # as b2RevoluteJointDef(bodyA=, bodyB=) sets it
            world.CreateJoint(joint_def)
            legs.append(leg)
        self.legs = tuple(legs)
        contacts.lander = lander
        contacts.legs = self.legs


def step_landers(
    landers: list[Lander],
    actions: list[int],
    dispersion: list[list[float]],
    before: list[list[float]],
    forces: list | None,
) -> list[tuple]:
    """One physics step of each lander; returns raw rows (x, y, vx, vy, angle, w, leg0, leg1, awake,
    game_over), flat.

    `before` holds each lander's (x, y, angle) after its last step (Box2D keeps them until the next
    world step); `dispersion` the two uniform [0, 1) draws of this step; `forces` an (fx, fy) per
    lander or None, applied first with wake=False as wrappers.RandomForce does.
    """
    rows = []
    extend = rows.extend
    if forces is None:
        forces = (None,) * len(landers)
    for env, a, (r0, r1), (px, py, angle), force in zip(
        landers, actions, dispersion, before, forces
    ):
        lander = env.lander
        if force is not None:
            lander.ApplyForceToCenter(force, False)
        if a:
            d0 = (-1.0 + 2.0 * r0) / SCALE
            d1 = (-1.0 + 2.0 * r1) / SCALE
            tip0, tip1 = math.sin(angle), math.cos(angle)
            side0, side1 = -tip1, tip0
            if a == 2:
                ox = tip0 * (_MAIN_Y + 2 * d0) + side0 * d1
                oy = -tip1 * (_MAIN_Y + 2 * d0) - side1 * d1
                lander.ApplyLinearImpulse(
                    (-ox * MAIN_ENGINE_POWER * 1.0, -oy * MAIN_ENGINE_POWER * 1.0),
                    (px + ox, py + oy),
                    True,
                )
            else:
                direction = a - 2
                ox = tip0 * d0 + side0 * (3 * d1 + direction * SIDE_ENGINE_AWAY / SCALE)
                oy = -tip1 * d0 - side1 * (3 * d1 + direction * SIDE_ENGINE_AWAY / SCALE)
                pos = (px + ox - tip0 * 17 / SCALE, py + oy + tip1 * SIDE_ENGINE_HEIGHT / SCALE)
                lander.ApplyLinearImpulse(
                    (-ox * SIDE_ENGINE_POWER * 1.0, -oy * SIDE_ENGINE_POWER * 1.0), pos, True
                )
        env.world.Step(DT, 6 * 30, 2 * 30)
        c = env.contacts
        p, v = lander.position, lander.linearVelocity  # .x/.y: pybox2d's .tuple is a Python lambda
        legs = c.leg_contact
        extend((p.x, p.y, v.x, v.y, lander.angle, lander.angularVelocity))
        extend((legs[0], legs[1], lander.awake, c.game_over))
    return rows
