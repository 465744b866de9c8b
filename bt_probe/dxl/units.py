"""The MX-106(2.0)'s units (ROBOTIS e-manual), in one place for the emulator and the backend.

Raw values on the bus are integers in these units; `backends/servo_joint.py` turns them into
a joint's SI angle and torque with the robot file's calibration.
"""

from __future__ import annotations

import math

#: Present/Goal Position counts per turn (2048 = 0 rad on a centred horn).
COUNTS_PER_REV = 4096
COUNTS_PER_RAD = COUNTS_PER_REV / (2.0 * math.pi)
RAD_PER_COUNT = 2.0 * math.pi / COUNTS_PER_REV
#: Present Velocity / Profile Velocity / Velocity Limit unit: 0.229 rev/min.
VELOCITY_UNIT_RPM = 0.229
VELOCITY_UNIT_RAD_S = VELOCITY_UNIT_RPM * 2.0 * math.pi / 60.0
#: Profile Acceleration unit: 214.577 rev/min².
ACCELERATION_UNIT_RAD_S2 = 214.577 * 2.0 * math.pi / 3600.0
#: Present Current unit: 3.36 mA.
CURRENT_UNIT_MA = 3.36
CURRENT_UNIT_A = CURRENT_UNIT_MA * 1e-3
#: Bus Watchdog unit (s): 20 ms; Return Delay Time unit (s): 2 µs.
WATCHDOG_UNIT_S = 0.020
RETURN_DELAY_UNIT_S = 2e-6
