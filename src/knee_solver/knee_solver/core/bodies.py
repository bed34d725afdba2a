"""Names, order and pose conventions of the bodies every solver kernel shares.

Data form
---------
Poses of all bodies travel together as arrays indexed by ``BODY_INDEX``:

- ``R_world_body``: (n_bodies, 3, 3) float64, rotation of each body frame in
  the world frame, so ``x_world = R @ x_body + p``.
- ``p_world_body_m``: (n_bodies, 3) float64, body-frame origin in the world, m.
- ``v_world_body_m_per_s``: (n_bodies, 3) float64, velocity of the origin, m/s.
- ``w_world_body_rad_per_s``: (n_bodies, 3) float64, angular velocity, rad/s.

Wrenches returned by force kernels are in the world frame, forces in N and
moments in N m **about each body's origin** (not its centre of mass).

A body's frame coincides with the specimen frame at the reference pose (full
extension, the pose of the specimen scan), so every point of a specimen file
is already in body coordinates. The quadriceps clamp is kinematic: the rig
moves it along the femoral long axis by the quadriceps actuator's travel.
"""

BODY_NAMES = ("femur", "tibia", "patella", "quadriceps")
BODY_INDEX = {name: index for index, name in enumerate(BODY_NAMES)}
N_BODIES = len(BODY_NAMES)
