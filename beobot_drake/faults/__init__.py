"""Sensor and module faults the sim station injects (issue 14; DESIGN.md "Faults").

``fault_spec`` parses ``--fault`` specs, ``transforms`` is what each sensor
fault does to the data, ``kidnap`` moves the robot, ``fault_report`` is what
the run summary says about each fault. The robot's response is the safety
layer's (``beobot_drake/hardware/plausibility.py``, ``safety.py``), the same
on the sim and the hardware station. §3.2.3 (last paragraph) says a module
that loses its sensor falls back on other events; it is silent on what the
robot should do, so the safe choice is made per sensor:

- the LRF is the only guard against collisions: lost, blind (NaN or 0
  ranges) or short, the robot stops until good scans are back;
- the IMU and the encoders carry every local map and the odometry: lost or
  implausible (a compass jump the gyro did not feel, a counter reset), the
  robot stops;
- without the camera the brain can go on (road following and localization
  fall back to odometry, §3.2.3) with the LRF guarding, at a capped speed;
- faults no plausibility check can see from one sensor (a gyro stuck near
  its true value, a slipping wheel, a module overrun, a kidnap) let the robot
  drive on; the summary says what it did.
"""
