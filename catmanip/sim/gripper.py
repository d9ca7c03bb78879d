# SPDX-License-Identifier: BSD-3-Clause
"""The physical parallel-jaw gripper of robot execution: its settings, stated and tested.

A grasp holds by friction, as a real gripper's does (``grasp="friction"``, the default of
:mod:`catmanip.sim.execute`): the gripper is a hand body with two fingers on slide joints along the tcp's x
axis, each driven by a MuJoCo position actuator whose force is limited to :data:`FINGER_FORCE`. A close
command sets the fingers' target past the middle (:data:`FINGER_OVERDRIVE`), so that each finger moves in
(about :data:`CLOSING_SPEED`, set by the joint damping) until it meets the object and then presses with the
full force: force balance. An open command drives them back to their stops. The finger pads have friction
:data:`PAD_FRICTION` with torsional friction (``condim`` :data:`PAD_CONDIM`) and contact softness
:data:`PAD_SOLREF`, :data:`PAD_SOLIMP`; they have MuJoCo ``priority`` 1, so these hold in every pad contact
whatever the object's own settings (the objects have friction 1.0). The world's solver uses elliptic cones
with ``impratio`` 10 (:class:`~catmanip.sim.world.World`).

The hand follows the arm exactly: its pose and velocity (a free joint's ``qpos`` and ``qvel``) are set
from the arm's forward kinematics before every physics step, as the arm's links are (kinematic replay).
It is heavy (:data:`HAND_MASS`) and gravity-compensated, so that within a step the contact forces of what it
holds barely move it (it stands in for an arm that is position-controlled and stiff); the fingers are
gravity-compensated too. Their slide joints move freely within the step: the grip is physics.

What counts as grasped (:mod:`catmanip.sim.execute`): after the close, while the tcp lifts, the object in
contact with both fingers whose pose relative to the tcp stays within :data:`HOLD_TOLERANCE_M` and
:data:`HOLD_TOLERANCE_DEG` over the first :data:`LIFT_WINDOW_M` of the tcp's motion; a finger opening below
:data:`CLOSED_OPENING` reads as "closed on nothing", what a real gripper's finger position says.
"""

from __future__ import annotations

__all__ = [
    "CLOSED_OPENING",
    "CLOSING_SPEED",
    "FINGER_DAMPING",
    "FINGER_FORCE",
    "FINGER_KP",
    "FINGER_MASS",
    "FINGER_OVERDRIVE",
    "GRASP_MODES",
    "HAND_MASS",
    "HOLD_TOLERANCE_DEG",
    "HOLD_TOLERANCE_M",
    "LIFT_WINDOW_M",
    "PAD_CONDIM",
    "PAD_FRICTION",
    "PAD_SOLIMP",
    "PAD_SOLREF",
]

#: How grasps are simulated: ``"friction"`` (the physical gripper) or ``"weld"`` (the object is glued to
#: the tcp at the close command when it lies between the pads; the scripted demonstrator's hand and an
#: option for comparison).
GRASP_MODES = ("friction", "weld")
#: Most force of each finger, N (common electric parallel grippers give 20-70 N; the Franka hand 70 N).
FINGER_FORCE = 40.0
#: Position gain of the finger actuators, N/m (saturates at :data:`FINGER_FORCE` 5 mm from the target).
FINGER_KP = 8000.0
#: Damping of the finger slides, N s/m: the closing speed is about ``FINGER_FORCE / FINGER_DAMPING``.
FINGER_DAMPING = 400.0
#: About how fast a finger closes, m/s.
CLOSING_SPEED = FINGER_FORCE / FINGER_DAMPING
#: How far past the middle a close command sets the fingers' target, metres (so that the force saturates).
FINGER_OVERDRIVE = 0.01
#: Mass of each finger, kg.
FINGER_MASS = 0.05
#: Mass of the hand body, kg: heavy, as a stiff arm is (its pose is set every step; gravity-compensated).
HAND_MASS = 20.0
#: Sliding, torsional (m) and rolling (m) friction of the finger pads (rubber-like; the torsional
#: coefficient is that of a contact patch about 2 cm across).
PAD_FRICTION = (1.0, 0.02, 0.0001)
#: Contact dimensionality of the pads: normal, two tangential and torsional friction.
PAD_CONDIM = 4
#: Contact softness of the pads: time constant (s, 5x the 2 ms timestep) and damping ratio. Stiffer pads
#: (2x the timestep) chatter against flat faces at 40 N and let boxes slide out; measured, see the tests.
PAD_SOLREF = (0.01, 1.0)
#: Contact impedance of the pads (MuJoCo's solimp: d0, dwidth, width in metres).
PAD_SOLIMP = (0.9, 0.95, 0.001)
#: A finger opening below this means the fingers closed on nothing, metres.
CLOSED_OPENING = 0.003
#: Over how much of the tcp's motion after the close the grasp is judged, metres.
LIFT_WINDOW_M = 0.05
#: Most translation of the held object relative to the tcp over the lift (and over the hold), metres.
HOLD_TOLERANCE_M = 0.005
#: Most rotation of the held object relative to the tcp over the lift (and over the hold), degrees.
HOLD_TOLERANCE_DEG = 5.0
