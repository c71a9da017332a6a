"""Issue 35: the fuzzing properties, shared by the suite (`tests/fuzz/test_fuzz.py`, fixed seeds, a small budget)
and `benchmarks/fuzz.py --minutes N` (the same properties for longer).

Each property takes what a hostile author would hand the twin — a RAPID module made from the grammar (valid, or
broken by a mutation), a system folder's CFG files, an RWS request, a socket frame's bytes, an EGM datagram — and
asserts what the twin promises of any input: a named refusal (a `LoadError`, a RAPID error, an HTTP status) or a
result, never a Python exception; nothing written outside the folder it was given; a run that ends within its
bound. The generators are `hypothesis` strategies written for the twin (no grammar taken from elsewhere).
"""

from __future__ import annotations

import socket
import tempfile
from pathlib import Path

from hypothesis import strategies as st

# ---------------------------------------------------------------------- RAPID modules from the grammar
NAMES = ("a", "b", "n", "s", "p", "f", "big")
#: numbers a statement uses: in RAPID's range, some at its edge (3.4E38, 1E-45) so that arithmetic overflows at run time
NUMBERS = st.one_of(st.integers(-5, 100).map(str), st.sampled_from(
    ["0", "1.5", "-0", "3E38", "3.4E38", "1E-45", "0.1", "8388608", "2147483648", "65536"]))
#: and beyond it, where a declaration takes one (a load error at its line), in a module of ten or so
OUT_OF_RANGE = st.sampled_from(["1E400", "4E38", "1E39", "-1E400"])
STRINGS = st.sampled_from(['""', '"abc"', '"1E400"', '"[1,2,3]"', '"[1E400,0,0]"', '"\\00"', '"../x"', '"HOME:"',
                           '"' + "x" * 80 + '"', '"spy()"', '"-3E38"', '"nan"', '"inf"', '"127.0.0.1"'])
NUM_FUNCS = ("Abs", "Sqrt", "Exp", "Round", "Trunc", "Sin", "Cos", "Pow", "StrLen")
FILES = st.sampled_from(['"HOME:/log.txt"', '"HOME:/../escape.txt"', '"HOME:/a/b.txt"', '"HOME:/.hidden"',
                         '"/etc/passwd"', '"pc1:/x.txt"', '"RAMDISK:/x"', '"HOME:/x\\00y"'])


def _num_expr(depth: int):
    leaf = st.one_of(NUMBERS, st.sampled_from(["n", "m", "big", "StrLen(s)", "i"]))
    if depth <= 0:
        return leaf
    sub = _num_expr(depth - 1)
    return st.one_of(
        leaf,
        st.tuples(sub, st.sampled_from(["+", "-", "*", "/", " DIV ", " MOD "]), sub).map(lambda t: f"({t[0]}{t[1]}{t[2]})"),
        st.tuples(st.sampled_from(NUM_FUNCS), sub).map(
            lambda t: f"Pow({t[1]}, 2)" if t[0] == "Pow" else f"StrLen(NumToStr({t[1]}, 2))" if t[0] == "StrLen"
            else f"{t[0]}({t[1]})"),
        st.tuples(sub, sub).map(lambda t: f"Round({t[0]} \\Dec:={t[1]})"),
    )


def _statement(depth: int):
    e = _num_expr(2)
    simple = st.one_of(
        e.map(lambda x: f"m := {x};"),
        st.tuples(e, e).map(lambda t: f"big := a{{{t[0]}}} + {t[1]};"),
        e.map(lambda x: f"s := NumToStr({x}, 3);"),
        st.tuples(STRINGS, e, e).map(lambda t: f"s := StrPart({t[0]}, {t[1]}, {t[2]});"),
        STRINGS.map(lambda x: f"ok := StrToVal({x}, p);"),
        STRINGS.map(lambda x: f"ok := StrToVal({x}, m);"),
        e.map(lambda x: f"TPWrite \"v\" \\Num:={x};"),
        STRINGS.map(lambda x: f"TPWrite {x};"),
        st.tuples(FILES, st.sampled_from(["\\Write", "\\Append", "\\Read", "\\Write \\Bin", "\\Read \\Bin"])).map(
            lambda t: f"Open {t[0]}, f {t[1]};\nWrite f, \"line\";\nClose f;"),
        FILES.map(lambda x: f"RemoveFile {x};"),
        st.tuples(FILES, FILES).map(lambda t: f"CopyFile {t[0]}, {t[1]};"),
        st.tuples(STRINGS, e).map(lambda t: f"SocketCreate d;\nSocketConnect d, {t[0]}, {t[1]} \\Time:=0.1;"),
        st.tuples(STRINGS, e).map(lambda t: f"SocketCreate d;\nSocketBind d, {t[0]}, {t[1]};\nSocketClose d;"),
        e.map(lambda x: f"a{{{x}}} := 1;"),
        e.map(lambda x: f"WaitTime {x};"),
        st.just("m := f(n);"),
    )
    if depth <= 0:
        return simple
    body = st.lists(_statement(depth - 1), min_size=1, max_size=3).map("\n".join)
    return st.one_of(
        simple,
        st.tuples(e, body).map(lambda t: f"IF {t[0]} > 0 THEN\n{t[1]}\nENDIF"),
        st.tuples(st.integers(0, 40), body).map(lambda t: f"FOR i FROM 1 TO {t[0]} DO\n{t[1]}\nENDFOR"),
    )


@st.composite
def rapid_modules(draw, broken: bool = False) -> str:
    """A module of the twin's grammar: data of every kind the statements use (sizes and values drawn, some out
    of range), a recursive FUNC, a main of drawn statements with an ERROR handler (TRYNEXT) or without; broken:
    the same text with a few characters deleted, duplicated or replaced."""
    rare = lambda: draw(st.integers(0, 9)) == 7  # noqa: E731 - a case beyond the range in one module of ten or so
    dims = draw(st.sampled_from(["3", "10", "n", "n,2", "100", "0", "-1"])) if not rare() else draw(
        st.sampled_from(["2000,2000", "1E400", "3000,3000,3000"]))
    init = draw(OUT_OF_RANGE if rare() else NUMBERS)
    depth = draw(st.sampled_from(["0", "n - 1", "n + 1", "n"]))
    stmts = draw(st.lists(_statement(2), min_size=1, max_size=8))
    handler = draw(st.sampled_from(["", "ERROR\n  TRYNEXT;\n", "ERROR\n  RETURN;\n", "ERROR\n  RAISE;\n"]))
    text = (f"MODULE Fuzz\n  CONST num n := {draw(st.integers(-2, 60))};\n  VAR num big := {init};\n"
            f"  VAR num a{{{dims}}};\n  VAR num m;\n  VAR string s := \"x\";\n  VAR pos p;\n  VAR bool ok;\n  VAR iodev f;\n"
            f"  VAR socketdev d;\n  VAR num i;\n"
            f"  FUNC num f(num k)\n    IF k <= 0 RETURN 0;\n    RETURN f({depth}) + f(k - 2) + 1;\n  ENDFUNC\n"
            f"  PROC main()\n" + "\n".join(stmts) + f"\n  {handler}ENDPROC\nENDMODULE\n")
    if broken:
        for _ in range(draw(st.integers(1, 4))):
            if not text:
                break
            i = draw(st.integers(0, len(text) - 1))
            op = draw(st.sampled_from(["delete", "duplicate", "replace"]))
            ch = draw(st.sampled_from(list("();:=,{}[]\"\\%!\n\x00ÿ") + ["ENDPROC", "IF", "1E400"]))
            text = text[:i] + (ch if op == "replace" else text[i:i + 1] * 2 if op == "duplicate" else "") + text[i + 1:]
    return text


def check_rapid_module(text: str, seconds: float = 3.0) -> str:
    """Load the module; when it loads, run its main in simulated time for ``seconds`` in a folder of its own.
    Returns how it ended: "load error", "done", "rapid error", "time". Anything else raises."""
    import simpy

    from controller.irc5 import IRC5, run_simpy
    from controller.programs.modules import mounts_for
    from controller.rapid.lang.interp import bind, load
    from controller.rapid.lang.parser import LoadError

    try:
        prog = load([(text, "fuzz.mod")])
    except LoadError as exc:
        assert exc.diagnostics and all(str(d) for d in exc.diagnostics)
        return "load error"
    with tempfile.TemporaryDirectory() as root:
        home, beside = Path(root) / "home", Path(root) / "beside"
        home.mkdir()
        beside.mkdir()
        (beside / "keep.txt").write_text("keep")
        c = IRC5()
        c.networks = ("127.0.0.0/8",)
        task = bind(prog, c, mounts_for(home), out=[])
        env = simpy.Environment()
        env.process(run_simpy(env, c, task.run(), name=prog.name))
        try:
            env.run(until=seconds)
        finally:
            task.close()
        assert sorted(p.name for p in Path(root).iterdir()) == ["beside", "home"], "something was written outside"
        assert [p.name for p in beside.iterdir()] == ["keep.txt"] and (beside / "keep.txt").read_text() == "keep"
        if c.fault is not None:
            assert c.fault.name.startswith("ERR_"), c.fault
            return "rapid error"
        return "done" if not c.running else "time"


# ---------------------------------------------------------------------- CFG files
CFG_VALUES = st.one_of(NUMBERS, st.sampled_from(['"0-7"', '"0-4000000000"', '"7-0"', '"a-b"', '"0-3,8-11"', "1e999",
                                                 '"All"', '"HOME:/a.mod"', '"HOME:/../x.mod"', '"T_ROB1"', '""']))
ATTRS = ("Name", "SignalType", "Default", "DeviceMap", "Access", "MinLog", "MaxLog", "Type", "File", "Task",
         "MotionTask", "Entry", "Shared", "Status", "Signal")


@st.composite
def cfg_folders(draw) -> dict:
    """SYS.cfg and EIO.cfg of a system folder: drawn attributes on the types the twin reads, and a mutation."""
    def instance():
        pairs = draw(st.lists(st.tuples(st.sampled_from(ATTRS), st.one_of(CFG_VALUES, st.just(None))), max_size=5))
        return "      " + " ".join(f"-{k}" + ("" if v is None else f" {v}") for k, v in pairs) + "\n"

    sys_text = ("SYS:CFG_1.0:6:0::\n#\nCAB_TASKS:\n\n      -Name \"T_ROB1\" -Type \"NORMAL\" -MotionTask\n"
                + instance() + "#\nCAB_TASK_MODULES:\n\n      -File \"HOME:/a.mod\" -Task \"T_ROB1\"\n" + instance())
    kind = draw(st.sampled_from(["DI", "DO", "AI", "AO", "GI", "GO", "XX"]))
    eio_text = ("EIO:CFG_1.0:6:1::\n#\nEIO_SIGNAL:\n\n      -Name \"s1\" -SignalType \"" + kind + "\" "
                + instance().strip() + "\n" + instance() + "#\nSYSSIG_OUT:\n\n" + instance())
    if draw(st.booleans()):
        i = draw(st.integers(0, len(eio_text) - 1))
        eio_text = eio_text[:i] + draw(st.sampled_from(["\\\n", "#", "\x00", "-", '"', ":"])) + eio_text[i + 1:]
    return {"SYS.cfg": sys_text, "EIO.cfg": eio_text}


def check_cfg_folder(files: dict) -> str:
    from controller.irc5 import IRC5
    from controller.irc5.system import System, load_system
    from controller.rapid.lang.parser import LoadError

    with tempfile.TemporaryDirectory() as root:
        folder = Path(root)
        (folder / "HOME").mkdir()
        (folder / "HOME" / "a.mod").write_text("MODULE a\n  PROC main()\n    TPWrite \"a\";\n  ENDPROC\nENDMODULE\n")
        for name, text in files.items():
            (folder / name).write_text(text, encoding="latin-1")
        try:
            cfg = load_system(folder)
        except LoadError as exc:
            assert exc.diagnostics and all(d.message for d in exc.diagnostics)
            return "load error"
        try:
            System(cfg, IRC5(), mounts=None).close()
        except LoadError:
            return "load error"
        return "loaded"


# ---------------------------------------------------------------------- frames (socket and files) and EGM datagrams
FRAME_BYTES = st.one_of(
    st.binary(max_size=200),
    st.lists(st.one_of(NUMBERS, st.sampled_from(["nan", "inf", "-inf", "", " ", "1e", "--1", "0x10", "１"])),
             min_size=0, max_size=7).map(lambda xs: ":".join(xs).encode("utf-8")),
)


def check_frame(data: bytes) -> str:
    """A frame's text as the twin's producer side and the controller's parser read it: a vector within range, or
    the named FrameError."""
    import math

    from controller.irc5.controller import NUM_MAX
    from controller.transport.files import FrameError, parse_frame, parse_pose_frame

    text = data.decode("latin-1")
    out = "refused"
    for parse in (parse_frame, parse_pose_frame):
        try:
            v = parse(text)
        except FrameError as exc:
            assert str(exc)
            continue
        assert all(math.isfinite(x) and abs(x) <= NUM_MAX for x in v), v
        out = "taken"
    return out


def egm_datagrams():
    from controller.egm.messages import EgmSensor

    def sensor(t):
        m = EgmSensor()
        m.header.seqno, m.header.tm = t[0], t[1]
        m.planned.cartesian.pos.x, m.planned.cartesian.pos.y, m.planned.cartesian.pos.z = t[2]
        return m.SerializeToString()

    floats = st.floats(allow_nan=True, allow_infinity=True, width=64)
    return st.one_of(st.binary(max_size=300),
                     st.tuples(st.integers(0, 2 ** 32 - 1), st.integers(0, 2 ** 32 - 1),
                               st.tuples(floats, floats, floats)).map(sensor))


class EgmTarget:
    """The robot side of one EGM pose session on real UDP (the loopback), and a sender bound to its sensor's
    address: `check` sends datagrams and runs one cycle's read, which must count each as taken or refused."""

    def __init__(self):
        from controller.egm.robot import EgmRobot
        from controller.irc5 import IRC5

        self.sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sender.bind(("127.0.0.1", 0))
        self.robot = EgmRobot(IRC5(), {"EGMSensor": self.sender.getsockname()})
        self.ident = self.robot.get_id()
        self.robot.setup(self.ident, "EGMSensor", "pose", None)
        self.session = self.robot.session(self.ident)

    def check(self, datagrams: list[bytes]) -> None:
        import select

        import numpy as np

        s = self.session
        for d in datagrams:
            self.sender.sendto(d, s.sock.getsockname())
        cycles = 0
        while select.select([s.sock], [], [], 0.5 if cycles == 0 else 0.0)[0]:  # every datagram read, cycle by cycle
            self.robot._read(s, 0.004 * cycles)
            cycles += 1
            assert cycles <= len(datagrams) + 1, "a cycle's read left datagrams behind without a burst"
        for q in (s.target_q, s.ref_q):  # whatever came, the robot's target stays a finite joint vector
            assert q is None or np.all(np.isfinite(q)), q

    def close(self) -> None:
        self.session.close()
        self.sender.close()
