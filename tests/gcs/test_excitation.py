"""`gcs.excitation`'s checks: every bad field is named with its SID_ parameter, and the
ground station's copy of the axis table agrees with the autopilot's (it may not import it).
"""

import math

import pytest

from autopilot.flight.excitation.setup import HELI_AXES as AP_HELI, PLANE_AXES as AP_PLANE
from autopilot.flight.excitation.setup import SignalType
from gcs.excitation import (HELI_AXES, PLANE_AXES, SIGNAL_TYPES, ExcitationSpec, ExcitationSpecError,
                            input_levels, magnitude_unit, resolve_axis)

pytestmark = pytest.mark.timeout(120)

GOOD = dict(axis="pitch", level="rate", signal="chirp", magnitude=10.0, f_start_hz=0.5, f_stop_hz=5.0,
            record_s=30.0)


@pytest.mark.timeout(10)
def test_axis_names_levels_and_units_match_the_autopilot():
    seen = {}
    for heli, names, table in ((True, HELI_AXES, AP_HELI), (False, PLANE_AXES, AP_PLANE)):
        for name in names:
            for level in input_levels(name, heli):
                number = resolve_axis(name, level, heli)
                axis = table[number]
                assert axis.level == level and axis.channel == ("height" if name == "altitude" else name)
                assert magnitude_unit(number) == (axis.unit or "-1..1")
                seen[number] = name
    # every axis the autopilot offers but its "recovery" duplicates (4-6) is reachable by name
    assert set(seen) == (set(AP_HELI) - {4, 5, 6}) | set(AP_PLANE)
    assert {SIGNAL_TYPES[k] for k in SIGNAL_TYPES} == set(SignalType.NAMES)


@pytest.mark.timeout(10)
def test_a_good_spec_gives_the_sid_values_with_the_axis_last_and_default_fades():
    values = ExcitationSpec(**GOOD).sid_values(heli=True)
    assert list(values)[-1] == "SID_AXIS" and values["SID_AXIS"] == 8
    assert values["SID_T_FADE_IN"] == 3.0 and values["SID_T_FADE_OUT"] == 1.5  # 10 % and 5 %
    assert "SID_ABORT_ANG" not in values  # left as the vehicle has it
    long = ExcitationSpec(**dict(GOOD, record_s=100.0, abort_alt_m=20.0)).sid_values(heli=True)
    assert long["SID_T_FADE_IN"] == 5.0 and long["SID_T_FADE_OUT"] == 2.0 and long["SID_ABORT_ALT"] == 20.0
    plane = ExcitationSpec(**dict(GOOD, axis="altitude", magnitude=5.0)).sid_values(heli=False)
    assert plane["SID_AXIS"] == 23
    numbered = ExcitationSpec(**dict(GOOD, axis="14")).sid_values(heli=True)
    assert numbered["SID_AXIS"] == 14  # a number is the vehicle's to judge


@pytest.mark.timeout(10)
@pytest.mark.parametrize("change, heli, field, words", [
    (dict(axis="elevator"), True, "axis", "axis (SID_AXIS) elevator: a plane axis"),
    (dict(axis="roll"), False, "axis", "axis (SID_AXIS) 'roll' unknown for a plane"),
    (dict(level="attitude"), True, "level", "level 'attitude' unknown for pitch"),
    (dict(signal="multisine"), True, "signal", "signal (SID_TYPE) 'multisine' unknown"),
    (dict(magnitude=0.0), True, "magnitude", "magnitude (SID_MAGNITUDE) must be positive, got 0"),
    (dict(magnitude=math.inf), True, "magnitude", "magnitude (SID_MAGNITUDE) must be a finite number"),
    (dict(axis="collective", magnitude=1.5), True, "magnitude", "1.5 beyond 1: on SID_AXIS 13 (mixer)"),
    (dict(f_start_hz=-1.0), True, "f_start_hz", "f_start_hz (SID_F_START_HZ) must be positive"),
    (dict(f_stop_hz=0.2), True, "f_stop_hz",
     "f_start_hz (SID_F_START_HZ) 0.5 must be below f_stop_hz (SID_F_STOP_HZ) 0.2"),
    (dict(record_s=0.0), True, "record_s", "record_s (SID_T_REC) must be positive"),
    (dict(record_s=3.0), True, "record_s", "record_s (SID_T_REC) 3 s must exceed the 4 s dwell"),
    (dict(fade_in_s=-1.0), True, "fade_in_s", "fade_in_s (SID_T_FADE_IN) must not be negative"),
    (dict(fade_in_s=20.0, fade_out_s=15.0), True, "fade_in_s", "20 + 15 s exceed record_s (SID_T_REC) 30 s"),
    (dict(abort_alt_m=-2.0), True, "abort_alt_m", "abort_alt_m (SID_ABORT_ALT) must not be negative"),
])
def test_bad_fields_are_named_with_their_parameter(change, heli, field, words):
    with pytest.raises(ExcitationSpecError) as caught:
        ExcitationSpec(**dict(GOOD, **change)).sid_values(heli)
    assert caught.value.field == field and words in str(caught.value), str(caught.value)


@pytest.mark.timeout(10)
def test_labels_name_the_front_ends_fields():
    spec = ExcitationSpec(**dict(GOOD, f_start_hz=3.0, f_stop_hz=1.0))
    with pytest.raises(ExcitationSpecError, match=r"^--f0 \(SID_F_START_HZ\) 3 must be below --f1 "
                                                  r"\(SID_F_STOP_HZ\) 1$"):
        spec.sid_values(True, {"f_start_hz": "--f0", "f_stop_hz": "--f1"})
    # a doublet has no dwell: 3 s is the vehicle's to judge against its pulses
    assert ExcitationSpec(**dict(GOOD, signal="doublet", record_s=3.0, fade_in_s=0.5,
                                 fade_out_s=0.5)).sid_values(True)["SID_TYPE"] == 2


@pytest.mark.timeout(10)
def test_plane_levels_default_to_the_mixer_and_the_rudder_has_no_angle():
    from gcs.excitation import default_level

    assert input_levels("elevator", False) == ("angle", "rate", "mixer")
    assert input_levels("rudder", False) == ("rate", "mixer")
    assert (default_level("elevator", False), default_level("pitch", True)) == ("mixer", "rate")
    assert [resolve_axis("elevator", None, False), resolve_axis("elevator", "angle", False),
            resolve_axis("rudder", "rate", False), resolve_axis("altitude", "rate", False)] == [21, 25, 28, 23]
    assert ExcitationSpec(axis="aileron", level="rate", magnitude=20.0).summary(False).endswith(
        "on aileron rate (SID_AXIS 26), 60 s")
    with pytest.raises(ExcitationSpecError, match="level 'angle' unknown for rudder; choose rate or mixer") as caught:
        resolve_axis("rudder", "angle", False)
    assert caught.value.field == "level"
