"""Issue 35, items 2 and 6: a client's values through RWS, as a real controller takes them — ``symbol data set``
takes a literal of the symbol's type (never an expression or a FUNC call), within RAPID's num range; a signal's
``lvalue`` is a finite number. Every refusal is a 400 with its reason; the controller goes on (its module's next
TPWrite prints), its lock is never held by a client's value.

`twin consumer --rws` in another process, the real client library (`abb_robot_client.rws.RWS`) beside plain
requests for what the library would not send."""

from __future__ import annotations

import time

import pytest
import requests

from tests.controller.rws.serving import start_rws_program

rws_mod = pytest.importorskip("abb_robot_client.rws")

USER, PASSWORD = "Default User", "robotics"
BOUND_S = 60.0  # a bound on a hang, never a time a case is expected to take
MODULE = """MODULE Values
    PERS num counter := 0;
    PERS num target := 1;
    PERS pos where := [1, 2, 3];
    PERS num calls := 0;
    FUNC num spy()
        calls := calls + 1;
        RETURN 5;
    ENDFUNC
    PROC main()
        WHILE TRUE DO
            counter := counter + 1;
            TPWrite "target", \\Num:=target;
            WaitTime 0.05;
        ENDWHILE
    ENDPROC
ENDMODULE
"""


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    proc, port, _ = start_rws_program(tmp_path_factory.mktemp("rws-values"), "values.mod", MODULE, "--seconds", "1800")
    s = requests.Session()
    s.auth = requests.auth.HTTPDigestAuth(USER, PASSWORD)
    yield {"port": port, "proc": proc, "session": s, "client": rws_mod.RWS(f"http://127.0.0.1:{port}")}
    proc.kill()
    proc.communicate()


def _set(served, name: str, value: str) -> requests.Response:
    url = f"http://127.0.0.1:{served['port']}/rw/rapid/symbol/data/RAPID/T_ROB1/{name}?action=set"
    return served["session"].post(url, data={"value": value}, timeout=BOUND_S)


def _counter_moves(client) -> None:
    """The module runs on: its counter grows (waited for as an event, bounded)."""
    first = client.get_rapid_variable_num("counter")
    t_end = time.monotonic() + BOUND_S
    while client.get_rapid_variable_num("counter") <= first:
        assert time.monotonic() < t_end, "the module stopped running"
        time.sleep(0.05)


@pytest.mark.parametrize("value", ["1E400", "-1E400", "1E39", "nan", "inf", "[1E400, 0, 0]"])
def test_a_number_beyond_the_num_range_is_refused_with_its_reason(served, value):
    name = "where" if value.startswith("[") else "target"
    r = _set(served, name, value)
    assert r.status_code == 400 and ("num range" in r.text or "literal" in r.text), r.text
    client = served["client"]
    assert client.get_rapid_variable_num("target") != float("inf")
    _counter_moves(client)  # the next TPWrite printed: the controller did not die
    assert served["proc"].poll() is None


@pytest.mark.parametrize("value", ["spy()", "1+1", "target", "2*spy()", "[spy(), 0, 0]"])
def test_set_takes_a_literal_never_an_expression_or_a_call(served, value):
    name = "where" if value.startswith("[") else "target"
    r = _set(served, name, value)
    assert r.status_code == 400 and "literal" in r.text, r.text
    assert served["client"].get_rapid_variable_num("calls") == 0  # the FUNC never ran


def test_a_huge_value_is_refused_fast_and_the_controller_stays_responsive(served):
    body = "[" + ",".join(["1"] * 150_000) + "]"  # 300 kB: over the literal's bound, refused before the lock
    r = _set(served, "where", body)
    assert r.status_code == 400 and "at most" in r.text, r.text[:200]
    _counter_moves(served["client"])


def test_literals_of_the_type_are_taken(served):
    client = served["client"]
    client.set_rapid_variable_num("target", 3.4e38)
    assert client.get_rapid_variable_num("target") == pytest.approx(3.4e38)
    client.set_rapid_variable("where", "[4, -5.5, 6E2]")
    assert client.get_rapid_variable("where").replace(" ", "") == "[4,-5.5,600]"
    assert _set(served, "where", "[1, 2]").status_code == 400  # a pos has three
    client.set_rapid_variable_num("target", 2)


def test_a_signal_value_that_is_not_finite_is_a_400(served):
    url = f"http://127.0.0.1:{served['port']}/rw/iosystem/signals/DO_Gripper?action=set"
    for v in ("inf", "nan", "1E400"):
        r = served["session"].post(url, data={"lvalue": v}, timeout=BOUND_S)
        assert r.status_code == 400 and "finite" in r.text, r.text
    r = served["session"].get(f"http://127.0.0.1:{served['port']}/rw/iosystem/signals/DO_Gripper", timeout=BOUND_S)
    assert r.status_code == 200


# ---------------------------------------------------------------------- fuzzed requests (issue 35)
from hypothesis import HealthCheck, given, settings, strategies as st  # noqa: E402

from tests.conftest import SCALE  # noqa: E402

VALUE_TEXT = st.one_of(st.text(max_size=40), st.sampled_from(
    ["1E400", "[1,2,3]", "[1E39,0,0]", "spy()", "TRUE", "\"s\"", "[[1,2],[3]]", "[", "]", "[1,,2]", "-", "1e", "+1",
     "\x00", "[" * 500, "9" * 400, "[\"a\"\"b\"]"]))
PATHS = st.sampled_from(["target", "where", "counter", "calls", "nothing", "../x", "T_ROB1", "", "%00", "where/x"])
NAMED = {200, 201, 204, 400, 403, 404, 405, 409, 411, 413, 414, 431, 503}


@settings(max_examples=60 * SCALE, derandomize=True, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(name=PATHS, value=VALUE_TEXT)
def test_fuzzed_symbol_values_are_a_named_status_and_the_controller_lives(served, name, value):
    r = _set(served, name, value)
    assert r.status_code in NAMED, (r.status_code, r.text[:200])
    assert r.status_code != 204 or name in ("target", "where", "counter", "calls")
    assert served["proc"].poll() is None
    assert served["client"].get_rapid_variable_num("calls") == 0  # no value ever ran the module's FUNC


def test_an_aggregate_nested_too_deep_is_a_400_not_a_crash(served):
    """5,000 opening brackets (within the literal's length) once reached Python's RecursionError in the reader."""
    r = _set(served, "where", "[" * 5000)
    assert r.status_code == 400 and "nested" in r.text, r.text[:200]
    _counter_moves(served["client"])
