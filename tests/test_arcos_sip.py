"""Server information packets: byte layout, decoding, odometry wrap-around, and the
server-side encoders the fake robot uses.

The byte layout is ARIA's ArRobot::processMotorPacket (type, x u16, y u16, th i16,
lvel i16, rvel i16, battery u8, stall/bumpers u16, control i16, flags u16, compass
u8, sonar count u8, (number u8, range u16) pairs, then the optional tail), every
multi-byte field little-endian.
"""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from body.arcos.packet import decode_packet, encode_packet
from body.arcos.params import MODELS
from body.arcos.angles import normalize_deg
from body.arcos.identity import (
    _CONFIG_WIRE,
    RobotConfig,
    RobotIdentity,
    decode_config,
    decode_sync2_reply,
    encode_config,
    encode_sync2_reply,
)
from body.arcos.sip import OdometryTracker, SonarMerger, decode_sip, encode_sip, is_sip
from body.errors import PacketError

UNIT = MODELS["p3dx-sh"]  # every conversion factor 1 except the angle
P2DX = MODELS["p2dx"]

# A minimal SIP laid out by hand: stopped, x = 16, y = 32 units, th = 1024 units
# (90 deg at 2 pi / 4096 rad/unit), wheels +100 / -100, battery 125 (12.5 V),
# stall/bumpers 0x0003 (left stall + front bumper 0), control 1024, flags 0x0001
# (motors on), compass 45 (90 deg), two sonars: #0 at 500, #7 at 1000.
MINIMAL_SIP = bytes.fromhex(
    "32" "1000" "2000" "0004" "6400" "9cff" "7d" "0300" "0004" "0100" "2d" "02"
    "00" "f401" "07" "e803"
)  # fmt: skip


def test_encode_sip_lays_out_the_fields_in_arias_order() -> None:
    frame = encode_sip(
        UNIT,
        x_mm=16,
        y_mm=32,
        theta_deg=90,
        battery_v=12.5,
        left_vel_mm_s=100,
        right_vel_mm_s=-100,
        moving=False,
        motors_enabled=True,
        left_stalled=True,
        front_bumpers=0b1,
        compass_deg=90,
        sonar=[(0, 500), (7, 1000)],
        with_tail=False,
    )
    assert decode_packet(frame) == MINIMAL_SIP


def test_decode_minimal_sip() -> None:
    sip = decode_sip(MINIMAL_SIP, UNIT)
    assert (sip.x_units, sip.y_units) == (16, 32)
    assert sip.theta_deg == pytest.approx(90.0, abs=0.01)
    assert (sip.left_vel_mm_s, sip.right_vel_mm_s, sip.vel_mm_s) == (100, -100, 0)
    assert sip.battery_v == pytest.approx(12.5)
    assert sip.left_stalled and not sip.right_stalled and sip.stalled
    assert (sip.front_bumpers, sip.rear_bumpers) == (1, 0)
    assert sip.control_heading_deg == pytest.approx(90.0, abs=0.01)
    assert sip.motors_enabled and not sip.sonar_enabled and not sip.estop_pressed
    assert not sip.moving
    assert sip.compass_deg == 90
    assert sip.sonar == ((0, 500.0), (7, 1000.0))
    assert sip.battery_exact_v is None and sip.extra == b""


def test_conversion_factors_apply_to_ranges_and_positions() -> None:
    sip = decode_sip(MINIMAL_SIP, P2DX)
    assert sip.sonar[1][1] == pytest.approx(1000 * 0.268)
    assert OdometryTracker(P2DX).update(sip)[:2] == pytest.approx((16 * 0.84, 32 * 0.84))


def test_position_counters_drop_bit_15() -> None:
    payload = bytearray(MINIMAL_SIP)
    payload[1:3] = (0x8010).to_bytes(2, "little")
    assert decode_sip(bytes(payload), UNIT).x_units == 0x0010


def test_tail_fields_are_decoded_when_present() -> None:
    frame = encode_sip(
        UNIT, x_mm=0, y_mm=0, theta_deg=0, battery_v=12.3, left_vel_mm_s=-50, right_vel_mm_s=50
    )
    sip = decode_sip(decode_packet(frame), UNIT)
    assert sip.battery_exact_v == pytest.approx(12.3)
    assert sip.charge_state == 0 and sip.fault_flags == 0
    # ARIA's fallback: (right - left) / 2 * DiffConvFactor [rad/s], sent in 0.1 deg/s.
    assert sip.rot_vel_deg_s == pytest.approx(round(math.degrees(50 * 0.0056) * 10) / 10)
    assert sip.moving


def test_partial_tail_and_extra_bytes_are_kept_not_fatal() -> None:
    sip = decode_sip(MINIMAL_SIP + bytes(5) + b"\x7b", UNIT)
    assert sip.digital_out == 0 and sip.battery_exact_v is None
    assert sip.extra == b"\x7b"


@pytest.mark.parametrize(
    "payload",
    [MINIMAL_SIP[:-1], MINIMAL_SIP[:10], b"\x20" + MINIMAL_SIP[1:], b""],
)
def test_truncated_or_foreign_packets_raise_packet_error(payload: bytes) -> None:
    with pytest.raises(PacketError) as caught:
        decode_sip(payload, UNIT)
    assert "\n" not in str(caught.value)


@pytest.mark.parametrize(
    "angle_deg, folded_deg",
    [(180.0, 180.0), (-180.0, 180.0), (540.0, 180.0), (-540.0, 180.0), (179.5, 179.5), (-179.5, -179.5),
     (360.0, 0.0), (-190.0, 170.0), (190.0, -170.0)],
)
def test_normalize_deg_folds_into_minus_180_exclusive_to_180_inclusive(angle_deg, folded_deg) -> None:
    assert normalize_deg(angle_deg) == folded_deg


def test_is_sip_accepts_every_0x3s_type() -> None:
    assert is_sip(b"\x32") and is_sip(b"\x3c") and not is_sip(b"\x20") and not is_sip(b"")


_state = st.fixed_dictionaries(
    {
        "x_mm": st.floats(-20000, 20000),
        "y_mm": st.floats(-20000, 20000),
        "theta_deg": st.floats(-720, 720),
        "battery_v": st.floats(0, 25.5),
        "left_vel_mm_s": st.floats(-2000, 2000),
        "right_vel_mm_s": st.floats(-2000, 2000),
        "motors_enabled": st.booleans(),
        "sonar_arrays": st.integers(0, 15),
        "estop_pressed": st.booleans(),
        "left_stalled": st.booleans(),
        "right_stalled": st.booleans(),
        "front_bumpers": st.integers(0, 0x7F),
        "rear_bumpers": st.integers(0, 0x7F),
        "compass_deg": st.floats(0, 358),
        "sonar": st.lists(st.tuples(st.integers(0, 15), st.floats(0, 5000)), max_size=16),
    }
)


@settings(max_examples=150, deadline=None)
@given(state=_state, model=st.sampled_from(sorted(MODELS)))
def test_decode_inverts_encode_within_quantisation(state: dict, model: str) -> None:
    params = MODELS[model]
    sip = decode_sip(decode_packet(encode_sip(params, **state)), params)
    tracker = OdometryTracker(params)
    x_mm, y_mm, theta_deg = tracker.update(sip)
    half_unit = params.dist_conv_factor / 2 + 1e-9
    if abs(state["x_mm"]) < 0x3FFF * params.dist_conv_factor:
        assert x_mm == pytest.approx(state["x_mm"], abs=half_unit)
    if abs(state["y_mm"]) < 0x3FFF * params.dist_conv_factor:
        assert y_mm == pytest.approx(state["y_mm"], abs=half_unit)
    angle_step = math.degrees(params.angle_conv_factor)
    assert abs(normalize_deg(theta_deg - state["theta_deg"])) <= angle_step
    assert sip.left_vel_mm_s == pytest.approx(state["left_vel_mm_s"], abs=0.5)
    assert sip.right_vel_mm_s == pytest.approx(state["right_vel_mm_s"], abs=0.5)
    assert sip.battery_v == pytest.approx(state["battery_v"], abs=0.05 + 1e-9)
    assert sip.motors_enabled == state["motors_enabled"]
    assert sip.sonar_enabled == bool(state["sonar_arrays"])
    assert sip.estop_pressed == state["estop_pressed"]
    assert (sip.left_stalled, sip.right_stalled) == (state["left_stalled"], state["right_stalled"])
    assert (sip.front_bumpers, sip.rear_bumpers) == (state["front_bumpers"], state["rear_bumpers"])
    assert abs(normalize_deg(sip.compass_deg - state["compass_deg"])) <= 1.0 + 1e-9
    assert [n for n, _ in sip.sonar] == [n for n, _ in state["sonar"]]
    for (_, got), (_, sent) in zip(sip.sonar, state["sonar"]):
        assert got == pytest.approx(sent, abs=params.range_conv_factor / 2 + 1e-9)


@settings(max_examples=100, deadline=None)
@given(
    start_mm=st.floats(-60000, 60000),
    step_fractions=st.lists(st.floats(-0.99, 0.99), min_size=1, max_size=30),
    model=st.sampled_from(["p2dx", "p3dx", "p2at"]),
)
def test_tracker_follows_the_robot_across_15_bit_wraps(start_mm, step_fractions, model) -> None:
    params = MODELS[model]
    tracker = OdometryTracker(params)
    # Steps up to just under half the 15-bit counter range: the tracker's stated limit.
    steps_mm = [f * (0x4000 - 2) * params.dist_conv_factor for f in step_fractions]

    def sip_at(x_mm: float):
        frame = encode_sip(params, x_mm=x_mm, y_mm=-x_mm, theta_deg=0, battery_v=12)
        return decode_sip(decode_packet(frame), params)

    first_x, first_y, _ = tracker.update(sip_at(start_mm))
    true_x = start_mm
    for step in steps_mm:
        true_x += step
        x_mm, y_mm, _ = tracker.update(sip_at(true_x))
        # Each absolute position is rounded to one unit, so a difference is off by <= 1 unit.
        assert x_mm - first_x == pytest.approx(true_x - start_mm, abs=params.dist_conv_factor + 1e-6)
        assert y_mm - first_y == pytest.approx(start_mm - true_x, abs=params.dist_conv_factor + 1e-6)


def test_tracker_crosses_the_wrap_forwards_and_back() -> None:
    tracker = OdometryTracker(UNIT)

    def at(units: int):
        payload = bytearray(MINIMAL_SIP)
        payload[1:3] = units.to_bytes(2, "little")
        return decode_sip(bytes(payload), UNIT)

    assert tracker.update(at(0x7FF0))[0] == -16  # first counter read nearest the origin
    assert tracker.update(at(0x0005))[0] == 5  # +21 units across the wrap
    assert tracker.update(at(0x7FFB))[0] == -5  # and back
    tracker.reset()
    assert tracker.update(at(0x0100))[0] == 0x100


def test_sonar_merger_keeps_the_latest_reading_of_each_sonar() -> None:
    merger = SonarMerger()
    params = UNIT

    def sip_with(readings):
        frame = encode_sip(params, x_mm=0, y_mm=0, theta_deg=0, battery_v=12, sonar=readings)
        return decode_sip(decode_packet(frame), params)

    merger.update(sip_with([(0, 800), (1, 900)]), timestamp_s=1.0)
    merger.update(sip_with([(1, 950), (2, 400)]), timestamp_s=1.1)
    readings = merger.readings()
    assert {n: r.range_mm for n, r in readings.items()} == {0: 800, 1: 950, 2: 400}
    assert readings[0].timestamp_s == 1.0 and readings[1].timestamp_s == 1.1
    assert merger.fresh(now_s=1.15, max_age_s=0.1) == {1: 950, 2: 400}


def test_sync2_reply_is_three_nul_terminated_strings_after_02() -> None:
    frame = encode_sync2_reply("MobileSim", "Pioneer", "p3dx")
    assert decode_packet(frame) == b"\x02MobileSim\x00Pioneer\x00p3dx\x00"
    assert decode_sync2_reply(decode_packet(frame)) == RobotIdentity("MobileSim", "Pioneer", "p3dx")


@pytest.mark.parametrize("payload", [b"\x02name\x00Pioneer\x00p2dx", b"\x03a\x00b\x00c\x00", b""])
def test_malformed_sync2_reply_raises(payload: bytes) -> None:
    with pytest.raises(PacketError):
        decode_sync2_reply(payload)


def test_config_wire_table_names_every_field_in_order() -> None:
    from dataclasses import fields

    assert [name for name, _ in _CONFIG_WIRE] == [f.name for f in fields(RobotConfig)]


def test_config_packet_round_trips_in_full_and_truncated() -> None:
    values = {}
    for index, (name, kind) in enumerate(_CONFIG_WIRE):
        values[name] = f"s{index}" if kind == "s" else index + (300 if kind == "H" else 0)
    full = RobotConfig(**values)
    payload = decode_packet(encode_config(full))
    assert payload[:4] == b"\x20s0\x00"
    assert decode_config(payload) == full
    short = RobotConfig("Pioneer", "p2dx", "1234", four_motors=0, rot_vel_top_deg_s=500)
    decoded = decode_config(decode_packet(encode_config(short)))
    assert decoded == short and decoded.trans_vel_top_mm_s is None


def test_config_without_its_strings_raises() -> None:
    with pytest.raises(PacketError):
        decode_config(b"\x20Pioneer\x00p2dx")


def test_encode_sip_refuses_values_a_sip_cannot_carry() -> None:
    with pytest.raises(PacketError):
        encode_sip(UNIT, x_mm=0, y_mm=0, theta_deg=0, battery_v=30.0)
    with pytest.raises(PacketError):
        encode_sip(UNIT, x_mm=0, y_mm=0, theta_deg=0, battery_v=12, left_vel_mm_s=40000)
    assert encode_packet(b"\x32")  # sanity: the framing itself is not the limit here
