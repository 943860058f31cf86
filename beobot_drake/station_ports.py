"""The station's port names: the one list of them (DESIGN.md "Station and brain ports").

The sim station and the hardware station export the same ports, and the
brain reads them by name; every other module imports these tuples.
"""

# Sensor outputs of the station, in the order the brain lists its inputs.
# ``low_laser_scan`` is the second, low planar laser (issue 17; §4.2), a ``LaserScan`` too.
SENSOR_PORTS: tuple[str, ...] = ("camera_image", "laser_scan", "low_laser_scan", "imu",
                                 "wheel_encoders")
# The station's one input: the brain's (or the driver's) command.
COMMAND_PORT = "motor_command"
# Every port of the station contract (the sim station adds evaluation ports beside them).
STATION_PORTS: tuple[str, ...] = (*SENSOR_PORTS, COMMAND_PORT)
