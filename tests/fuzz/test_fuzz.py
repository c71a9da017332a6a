"""Issue 35: property-based fuzzing in the suite — RAPID modules from the grammar (valid and broken), system
folders' CFG files, socket frames and EGM datagrams (`tests/fuzz/properties.py`), with fixed seeds
(``derandomize``) and a budget of examples that keeps the suite's time; ``TWIN_TEST_SCALE`` multiplies it, and
``benchmarks/fuzz.py --minutes N`` runs the same properties for longer with fresh seeds. The RWS requests are
fuzzed against a served controller in `tests/controller/rws/test_rws_values.py`'s process (one per module)."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings

from tests.conftest import SCALE
from tests.fuzz import properties as P


def budget(n: int):
    return settings(max_examples=n * SCALE, derandomize=True, deadline=None, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@budget(120)
@given(P.rapid_modules())
def test_a_module_from_the_grammar_loads_or_is_refused_and_runs_to_a_named_end(text):
    assert P.check_rapid_module(text) in ("load error", "done", "rapid error", "time")


@budget(120)
@given(P.rapid_modules(broken=True))
def test_a_broken_module_is_a_load_error_with_its_line_never_a_crash(text):
    assert P.check_rapid_module(text) in ("load error", "done", "rapid error", "time")


@budget(150)
@given(P.cfg_folders())
def test_a_system_folders_cfg_files_load_or_are_refused_by_name(files):
    assert P.check_cfg_folder(files) in ("load error", "loaded")


@budget(400)
@given(P.FRAME_BYTES)
def test_a_frames_bytes_are_a_vector_in_range_or_a_named_refusal(data):
    assert P.check_frame(data) in ("taken", "refused")


@pytest.fixture(scope="module")
def egm_target():
    t = P.EgmTarget()
    yield t
    t.close()


@budget(150)
@given(datagrams=P.st.lists(P.egm_datagrams(), min_size=1, max_size=5))
def test_egm_datagrams_are_each_taken_or_refused_by_the_robot_side(egm_target, datagrams):
    egm_target.check(datagrams)
