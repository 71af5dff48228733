"""Command client, stepped one message at a time with a fake clock."""

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.services.command import (CommandDenied, CommandResult, CommandSend, CommandTimeout,
                                  CommandUnsupported)
from tests.gcs.helpers import RttEstimator, Wire, from_vehicle

pytestmark = pytest.mark.timeout(120)

ARM = mavlink.MAV_CMD_COMPONENT_ARM_DISARM


def ack(command, result, progress=0):
    return from_vehicle(mavlink.MAVLink_command_ack_message(command, result, progress, 0, 255, 190))


def test_resends_with_incrementing_confirmation():
    wire = Wire()
    op = CommandSend(wire, (1, 1), RttEstimator(), ARM, [1], timeout=0.2, retries=3)
    op.start(0.0)
    op.handle_timeout(op.deadline)
    op.handle_timeout(op.deadline)
    assert [m.confirmation for m in wire.sent] == [0, 1, 2]
    op.handle_message(ack(ARM, 0), 0.5)
    assert op.done and op.result.result is CommandResult.ACCEPTED


def test_times_out_after_retries():
    op = CommandSend(Wire(), (1, 1), RttEstimator(), ARM, [1], timeout=0.1, retries=1)
    op.start(0.0)
    op.handle_timeout(op.deadline)
    op.handle_timeout(op.deadline)
    assert isinstance(op.error, CommandTimeout)
    assert "MAV_CMD_COMPONENT_ARM_DISARM" in str(op.error)


def test_denied_carries_the_mav_result_name():
    op = CommandSend(Wire(), (1, 1), RttEstimator(), ARM, [1])
    op.start(0.0)
    op.handle_message(ack(ARM, mavlink.MAV_RESULT_DENIED), 0.01)
    assert isinstance(op.error, CommandDenied)
    assert op.error.result is CommandResult.DENIED and "MAV_RESULT_DENIED" in str(op.error)


def test_in_progress_stops_resending_and_waits_for_final():
    wire = Wire()
    progress = []
    op = CommandSend(wire, (1, 1), RttEstimator(), 241, [], timeout=0.1, progress_timeout=2.0,
                     on_progress=progress.append)
    op.start(0.0)
    op.handle_message(ack(241, mavlink.MAV_RESULT_IN_PROGRESS, 40), 0.05)
    assert op.deadline == pytest.approx(2.05)
    op.handle_message(ack(241, mavlink.MAV_RESULT_IN_PROGRESS, 80), 1.0)
    op.handle_message(ack(241, mavlink.MAV_RESULT_ACCEPTED), 2.5)
    assert len(wire.sent) == 1 and progress == [40, 80] and op.done and op.error is None


def test_in_progress_then_silence_times_out():
    op = CommandSend(Wire(), (1, 1), RttEstimator(), 241, [], progress_timeout=1.0)
    op.start(0.0)
    op.handle_message(ack(241, mavlink.MAV_RESULT_IN_PROGRESS), 0.05)
    op.handle_timeout(op.deadline)
    assert isinstance(op.error, CommandTimeout)


def test_ack_for_another_command_is_ignored():
    op = CommandSend(Wire(), (1, 1), RttEstimator(), ARM, [1])
    op.start(0.0)
    op.handle_message(ack(mavlink.MAV_CMD_DO_SET_MODE, mavlink.MAV_RESULT_DENIED), 0.01)
    assert not op.done


def test_command_int_scales_position():
    wire = Wire()
    op = CommandSend(wire, (1, 1), RttEstimator(), mavlink.MAV_CMD_DO_REPOSITION,
                     [-1, 1, 0, 0, -35.3632621, 149.1652374, 20.0],
                     frame=mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
    op.start(0.0)
    msg = wire.sent[0]
    assert msg.get_type() == "COMMAND_INT" and (msg.x, msg.y, msg.z) == (-353632621, 1491652374, 20.0)
    op.handle_message(ack(mavlink.MAV_CMD_DO_REPOSITION, mavlink.MAV_RESULT_UNSUPPORTED), 0.1)
    assert isinstance(op.error, CommandUnsupported)
