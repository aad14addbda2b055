"""ShotRecord (one shot's outcome), its codes and its summary.json entry; UnreadableFile."""
import json
import pickle

import numpy as np
import pytest

from ldvkit.records import CONTRACT_KEYS, JSON_KEYS, FlagCode, ReasonCode, ShotRecord
from ldvkit.shot import ShotSet, UnreadableFile


def test_ok_record_json_has_the_contract_keys_in_order():
    r = ShotRecord("p01_r1.csv", 1, 2, impact_time_s=np.float64(1.5e-4), striker_velocity_m_s=0.93,
                   method="hertz", impact_offset_samples=4.2, fit_residual_V=np.float32(0.004))
    j = r.to_json()
    assert list(j) == list(JSON_KEYS) and list(j)[:7] == list(CONTRACT_KEYS)
    assert j["status"] == "ok" and j["reason"] is None and j["flags"] == []
    assert j["impact_time_s"] == 1.5e-4 and type(j["impact_time_s"]) is float
    assert j["fit_residual_V"] == pytest.approx(0.004)
    json.dumps(j, allow_nan=False)


def test_rejected_record_carries_code_and_text_and_json_is_strict():
    r = ShotRecord("x.csv", np.int64(3), 1, impact_time_s=float("nan"))
    r.reject(ReasonCode.SATURATED, "saturated LDV: 2 samples over range (first at t = 1e-4 s)")
    assert not r.ok and r.reason_code is ReasonCode.SATURATED
    j = r.to_json()
    assert j["status"] == "rejected" and j["reason"].startswith("saturated LDV")
    assert j["impact_time_s"] is None and j["particle"] == 3 and type(j["particle"]) is int
    json.dumps(j, allow_nan=False)
    # a rejection without text still says something
    assert ShotRecord("y", status="rejected").to_json()["reason"] == "rejected (no reason given)"


def test_flags_keep_text_and_code_side_by_side():
    r = ShotRecord("a")
    r.flag(FlagCode.V0_UNKNOWN)
    r.flag(FlagCode.POOR_FIT, "Hertz fit residual 4.1 x the trigger noise")
    assert r.flags == ["v0 unknown", "Hertz fit residual 4.1 x the trigger noise"]
    assert r.flag_codes == [FlagCode.V0_UNKNOWN, FlagCode.POOR_FIT]
    assert r.has_flag("poor fit") and not r.has_flag(FlagCode.NO_SIGNAL)
    assert r.to_json()["flags"] == r.flags


def test_bad_status_and_codes_are_refused():
    with pytest.raises(ValueError, match="status 'maybe'"):
        ShotRecord("x", status="maybe")
    with pytest.raises(ValueError):
        ShotRecord("x").reject("not a code", "why")


def test_mapping_view_for_former_dict_users():
    r = ShotRecord("f.csv", 2, 1, impact_time_s=1e-4)
    assert r["status"] == "ok" and r.get("reason") is None and r.get("nope", 5) == 5
    assert set(JSON_KEYS) <= set(r) and "flags" in r and dict(r.items())["particle"] == 2
    with pytest.raises(KeyError):
        r["nope"]


def test_reason_codes_are_distinct_labels():
    vals = [c.value for c in ReasonCode]
    assert len(vals) == len(set(vals)) and str(ReasonCode.UNREADABLE) == "unreadable"
    assert ReasonCode("record edge") is ReasonCode.RECORD_EDGE


def test_unreadable_file_is_a_pair_with_identity():
    e = UnreadableFile("p03_r2.csv", "line 4: bad", particle=3, repetition=2, striker_velocity_m_s=0.95)
    f, why = e
    assert (f, why) == ("p03_r2.csv", "line 4: bad") and e == ("p03_r2.csv", "line 4: bad")
    assert dict([e]) == {"p03_r2.csv": "line 4: bad"}
    back = pickle.loads(pickle.dumps(e))
    assert back == e and back.particle == 3 and back.repetition == 2 and back.striker_velocity_m_s == 0.95
    ss = ShotSet([], errors=[("a.csv", "why")])
    assert isinstance(ss.errors[0], UnreadableFile) and ss.errors[0].particle is None
    assert ss.copy().errors == [("a.csv", "why")]
