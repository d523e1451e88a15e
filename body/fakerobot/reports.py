"""What the fake firmware says of itself: the motor SIP of each cycle (with the
front-ring sonars it fired) and the CONFIG packet it answers CONFIG with, both
built from its state in the robot's own units."""

from __future__ import annotations

import math
from typing import Sequence

from body.arcos.identity import RobotConfig, encode_config
from body.arcos.params import RobotParams, SonarPose
from body.arcos.sip import encode_sip
from body.fakerobot.drive import DriveLimits, FirmwareDrive
from body.world import BodyWorld

SIP_CYCLE_S = 0.100  # [s] one server information packet per cycle, as ARCOS


class SonarFiring:
    """The front ring fired a few sonars per SIP cycle, round-robin, as the firmware
    does: each SIP carries only the ranges fired since the last one."""

    def __init__(self, ring: Sequence[SonarPose], per_sip: int) -> None:
        self._ring = tuple(ring)
        self._per_sip = int(per_sip)
        self._next = 0

    def fire(self, world: BodyWorld) -> list[tuple[int, float]]:
        """(sonar number, range [mm]) of the sonars fired this cycle."""
        count = len(self._ring)
        if count == 0:
            return []
        numbers = [(self._next + i) % count for i in range(min(self._per_sip, count))]
        self._next = (self._next + len(numbers)) % count
        ranges = world.sonar_ranges_mm([self._ring[n] for n in numbers])
        return list(zip(numbers, ranges))


def motor_sip(
    params: RobotParams,
    pose: Sequence[float],
    drive: FirmwareDrive,
    *,
    battery_v: float,
    motors_enabled: bool,
    estop_pressed: bool,
    stalled: bool,
    sonar: Sequence[tuple[int, float]],
    moving: bool,
) -> bytes:
    """The framed SIP for odometry ``pose`` (x_mm, y_mm, theta_deg) and the servos'
    present speeds; a stall shows on both wheels."""
    wheel_offset_mm_s = math.radians(drive.rot_vel_deg_s) / params.diff_conv_factor
    return encode_sip(
        params,
        x_mm=pose[0],
        y_mm=pose[1],
        theta_deg=pose[2],
        battery_v=battery_v,
        left_vel_mm_s=drive.trans_vel_mm_s - wheel_offset_mm_s,
        right_vel_mm_s=drive.trans_vel_mm_s + wheel_offset_mm_s,
        rot_vel_deg_s=drive.rot_vel_deg_s,
        motors_enabled=motors_enabled,
        estop_pressed=estop_pressed,
        sonar_arrays=1,
        left_stalled=stalled,
        right_stalled=stalled,
        control_heading_deg=drive.heading_goal_deg,
        sonar=sonar,
        moving=moving,
    )


def config_packet(
    identity: tuple[str, str, str], params: RobotParams, limits: DriveLimits, watchdog_s: float
) -> bytes:
    """The framed CONFIG packet: the identity, the model's top speeds, the present
    limits and plausible FLASH values for the rest."""
    name, robot_class, subclass = identity
    return encode_config(
        RobotConfig(
            robot_type=robot_class,
            subtype=subclass,
            serial_number="FAKE0001",
            four_motors=0,
            rot_vel_top_deg_s=round(params.max_rot_velocity_deg_s or 360),
            trans_vel_top_mm_s=round(params.max_velocity_mm_s or 2000),
            rot_accel_top_deg_s2=300,
            trans_accel_top_mm_s2=1000,
            pwm_max=1000,
            name=name,
            sip_cycle_ms=round(SIP_CYCLE_S * 1000),
            host_baud=0,
            aux1_baud=0,
            has_gripper=0,
            front_sonar=1,
            rear_sonar=0,
            low_battery_dv=110,
            rev_count=16570,
            watchdog_ms=round(watchdog_s * 1000),
            normal_motor_packets=0,
            stall_val=200,
            stall_count=100,
            joy_vel_mm_s=300,
            joy_rot_vel_deg_s=50,
            rot_vel_max_deg_s=round(limits.rot_vel_max_deg_s),
            trans_vel_max_mm_s=round(limits.trans_vel_max_mm_s),
            rot_accel_deg_s2=round(limits.rot_accel_deg_s2),
            rot_decel_deg_s2=round(limits.rot_decel_deg_s2),
            rot_kp=40,
            rot_kv=20,
            rot_ki=0,
            trans_accel_mm_s2=round(limits.trans_accel_mm_s2),
            trans_decel_mm_s2=round(limits.trans_decel_mm_s2),
        )
    )
