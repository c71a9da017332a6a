"""Controller room (RAPID language): the predefined error numbers (``ERR_*``) a program can test in ERRNO.

The names are RAPID's; the numbers are the twin's [assumed: the controller's values are not needed to run
a program, which compares ERRNO with the names]. User error numbers (``BookErrNo``, ``RAISE 10``) are 1-90."""

ERR_NAMES = (
    "ERR_ALRDYCNT", "ERR_ARGDUPCND", "ERR_ARGNAME", "ERR_ARGNOTPER", "ERR_ARGNOTVAR", "ERR_ARGVALUE",
    "ERR_ARRAY_SIZE", "ERR_AXIS_ACT", "ERR_AXIS_IND", "ERR_CALLPROC", "ERR_CNTNOTVAR", "ERR_DIVZERO",
    "ERR_EXCRTYMAX", "ERR_EXECPHR", "ERR_FILEACC", "ERR_FILEEXIST", "ERR_FILEOPEN", "ERR_FILNOTFND",
    "ERR_FNCNORET", "ERR_FRAME", "ERR_ILLDIM", "ERR_ILLQUAT", "ERR_ILLRAISE", "ERR_INOMAX", "ERR_MAXINTVAL",
    "ERR_MODULE", "ERR_MOTIONSUP", "ERR_NAME_INVALID", "ERR_NOTARR", "ERR_NOTEQDIM", "ERR_NOTINTVAL",
    "ERR_NOTPRES", "ERR_OUTOFBND", "ERR_OUTSIDE_REACH", "ERR_OVERFLOW", "ERR_PATH", "ERR_RANYBIN_EOF",
    "ERR_RCVDATA", "ERR_REFUNKDAT", "ERR_REFUNKFUN", "ERR_REFUNKPRC", "ERR_REFUNKTRP", "ERR_ROBLIMIT",
    "ERR_SC_WRITE", "ERR_SOCK_CLOSED", "ERR_SOCK_TIMEOUT", "ERR_STRTOOLONG", "ERR_SYM_ACCESS", "ERR_TP_MAXTIME",
    "ERR_UNKINO", "ERR_UNKPROC", "ERR_WAIT_MAXTIME", "ERR_WORLDZONE", "ERR_STACKOVERFLOW", "ERR_NOT_EMULATED",
    "ERR_ADDR_INUSE", "ERR_SOCK_ADDR_INUSE", "ERR_SOCK_UNSPEC", "ERR_ASYNCPROCESS", "ERR_UDPUC_COMM",
    # multitasking, interrupts, messages, I/O, rawbytes (appended: the numbers above keep theirs)
    "ERR_RMQ_DIM", "ERR_RMQ_FULL", "ERR_RMQ_INVALID", "ERR_RMQ_INVMSG", "ERR_RMQ_MSGSIZE", "ERR_RMQ_NAME",
    "ERR_RMQ_NOMSG", "ERR_RMQ_TIMEOUT", "ERR_RMQ_VALUE", "ERR_RANYBIN_CHK", "ERR_TASKNAME", "ERR_SIG_NAME",
    "ERR_AO_LIM", "ERR_GO_LIM", "ERR_NO_ALIASIO_DEF", "ERR_NORUNUNIT", "ERR_WAITSYNCTASK", "ERR_ERRNO_BOOKED",
    "ERR_TRAP_MOVE", "ERR_CIRCLE", "ERR_EXTAX", "ERR_MAXTIME", "ERR_FILESIZE", "ERR_TRAP_WAIT",
    # issue 35: a value an argument cannot take (ROS-Industrial's abb_driver handles ERR_ARGVALERR [code])
    "ERR_ARGVALERR",
    # issue 36: the error-recovery point's "every error" [doc: the kernel manual's error recovery with long jump]
    "LONG_JMP_ALL_ERR",
    # configuration and symbols at run time (ReadCfgData, WriteCfgData, GetDataVal, SetDataVal, SetDataSearch)
    "ERR_CFG_NOTFND", "ERR_CFG_ILLTYPE", "ERR_CFG_OUTOFBOUNDS", "ERR_CFG_LIMIT", "ERR_CFG_INTERNAL",
    "ERR_INVDIM", "ERR_SYMBOL_TYPE",
)

def _all_names() -> tuple:
    """The twin's names (their numbers kept) and then every other error name of the manuals
    (`controller.rapid.lang.reference`), so that a program may test any of them in ERRNO."""
    from controller.rapid.lang.reference import reference

    known = {n.lower() for n in ERR_NAMES}
    return ERR_NAMES + tuple(sorted(n for n in reference().errors if n.lower() not in known and n not in ALIASES))


#: the manual's spelling of an error the twin names otherwise: the same number
ALIASES = {"ERR_STRTOOLNG": "ERR_STRTOOLONG"}

#: name (lower case) -> number; the twin numbers them from 1001 up
ERR_NUMBERS = {n.lower(): 1001 + i for i, n in enumerate(_all_names())}
ERR_NUMBERS.update({a.lower(): ERR_NUMBERS[b.lower()] for a, b in ALIASES.items()})
ERR_BY_NUMBER = {}
for _name, _num in ERR_NUMBERS.items():
    ERR_BY_NUMBER.setdefault(_num, _name.upper())


#: the error number an error list of a handler names to take every error (``ERROR (LONG_JMP_ALL_ERR)``)
LONG_JMP_ALL_ERR = float(ERR_NUMBERS["long_jmp_all_err"])


def errno_of(name: str) -> float:
    """The number of an error name (``ERR_FILEOPEN``), or of an unknown name as ERR_ASYNCPROCESS's."""
    return float(ERR_NUMBERS.get(name.lower(), ERR_NUMBERS["err_asyncprocess"]))
