"""RAPID data values: validation, the predefined tables, Offs and work-object algebra."""

from __future__ import annotations

import numpy as np
import pytest

from controller.rapid import ConfData, Pose, RobTarget, SpeedData, WobjData, offs, parse_aggregate, speed, zone
from controller.errors import RapidDataError
from controller.programs.thesis_data import thesis_phome, thesis_wobj_camera


def test_predefined_tables_match_the_reference():
    assert speed("v100") == SpeedData(100, 500, 5000, 1000)
    assert speed("vmax").v_tcp == 10000
    z5 = zone("z5")
    assert (z5.finep, z5.pzone_tcp, z5.pzone_ori, z5.zone_ori) == (False, 5, 8, 0.8)
    assert zone("fine").is_fine and not z5.is_fine
    with pytest.raises(RapidDataError, match="predefined are fine, z0.*did you mean"):
        zone("z55")


def test_quaternions_must_be_unit():
    with pytest.raises(RapidDataError, match="ERR_ILLQUAT"):
        Pose((0, 0, 0), (1, 1, 0, 0))
    assert Pose((0, 0, 0), (0, 0.707106781, 0.707106781, 0)).rot[1] == pytest.approx(2 ** -0.5)


def test_offs_moves_in_the_work_object_and_keeps_the_rest():
    p = thesis_phome()
    q = offs(p, 10, -5, 2.5)
    assert q.trans == (p.trans[0] + 10, p.trans[1] - 5, p.trans[2] + 2.5)
    assert q.rot == p.rot and q.robconf == p.robconf and q.extax == p.extax
    w = thesis_wobj_camera()
    d = np.array(w.to_base(q).translation) - np.array(w.to_base(p).translation)
    # Wobj_camera: object x = base y, object y = base x, object z = -base z
    assert np.allclose(d * 1000, [-5, 10, -2.5], atol=1e-9)


def test_literal_reader_and_round_trip():
    assert parse_aggregate('[TRUE,"a b",[1,-2.5e3]]') == [True, "a b", [1.0, -2500.0]]
    for bad in ("[1,2", "[1,,2]", "[1 2]", "[1]]"):
        with pytest.raises(RapidDataError):
            parse_aggregate(bad)
    w = thesis_wobj_camera()
    p = thesis_phome()
    back = w.from_base(w.to_base(p), p.robconf)
    assert np.allclose(back.trans, p.trans, atol=1e-9) and back.robconf == p.robconf


@pytest.mark.parametrize("conf", [(0, 0, 0, 8), (0.5, 0, 0, 0), (9, 0, 0, 0), (0, 0, 0)])
def test_confdata_is_validated(conf):
    with pytest.raises(RapidDataError, match="confdata|robconf"):
        RobTarget((0, 0, 0), (1, 0, 0, 0), conf)
    assert ConfData(-1, 0, 0, 0).as_tuple() == (-1, 0, 0, 0)


def test_wobjdata_refuses_what_the_emulation_does_not_model():
    with pytest.raises(RapidDataError, match="robhold"):
        WobjData(robhold=True)
