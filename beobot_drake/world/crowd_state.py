"""Layout of the crowd's flat state vector (``CrowdModel.state_size``) and its bodies' sizes.

The state is a header, then one row per person of the pool, then one row per
service vehicle; a Drake system keeps it in discrete state. The body sizes are
facts shared by the model, the renderer (``systems/crowd.py``), the LRF
footprints and the crowd metrics, so they are constants, not settings.
"""

# Header of the state vector.
H_STEP, H_KEY, H_CLOCK, H_U_PEOPLE, H_U_VEHICLES, H_U_AGE, H_POPULATED = range(7)
HEADER_SIZE = 7
# One row per person.
PERSON_FIELDS = ("active", "x", "y", "vx", "vy", "seg", "dir", "lane", "speed", "mode",
                 "leader", "slot")
(P_ACTIVE, P_X, P_Y, P_VX, P_VY, P_SEG, P_DIR, P_LANE, P_SPEED, P_MODE, P_LEADER,
 P_SLOT) = range(len(PERSON_FIELDS))
# One row per vehicle.
VEHICLE_FIELDS = ("active", "x", "y", "yaw", "speed", "cruise", "seg", "dir")
V_ACTIVE, V_X, V_Y, V_YAW, V_SPEED, V_CRUISE, V_SEG, V_DIR = range(len(VEHICLE_FIELDS))
# A person's ``mode``.
WALK, CROSS = 0.0, 1.0

PERSON_RADIUS_M = 0.25
# Half diagonal of the 60 x 60 cm chassis (§3.2): the robot as a circle.
ROBOT_RADIUS_M = 0.42
VEHICLE_HALF_LENGTH_M = 1.2
VEHICLE_HALF_WIDTH_M = 0.6
# A circle around the cart for people stepping aside from it.
VEHICLE_RADIUS_M = 1.2
