"""Shared by the fmpy tests of tests/fmu: callbacks whose logger records.

fmpy formats the FMU's variadic log messages in a native proxy
(`fmpy.logging.addLoggerProxy`) that keeps ONE process-wide pointer to the
Python logger it forwards to (a `static` in fmpy's logging library), and
fmpy's own default callbacks go through the same proxy. Each call of
addLoggerProxy with a new Python logger replaces that pointer, so a
per-instance logger that is garbage collected leaves every later FMU
(including those on fmpy's default callbacks) logging through a dangling
pointer: a segmentation fault at the next message (seen when a discarded
step logged after tests/fmu/test_controller.py had run). So there is one
logger for the whole process, created here and never freed, and it
dispatches each message to the recorder of its instance by the
`componentEnvironment` pointer of the instance's callbacks; messages of
instances without a recorder are printed, as fmpy's default logger does.
"""

import itertools
from ctypes import POINTER, byref, c_double, c_int, c_size_t, c_uint, c_void_p

from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.logging import addLoggerProxy

_RECORDERS = {}
_KEYS = itertools.count(1)


def _dispatch(env, instance, status, category, message):
    entry = (status, category.decode(), message.decode())
    sink = _RECORDERS.get(env)
    if sink is None:
        print(f"[{status}] {instance.decode() if instance else ''}: {entry[2]}")
    else:
        sink.append(entry)


#: The process's one Python logger behind fmpy's proxy (never collected).
LOGGER = fmi2CallbackLoggerTYPE(_dispatch)


def recording_callbacks(messages):
    """fmi2CallbackFunctions whose logger appends (status, category, message)
    to `messages` (fmpy formats the variadic message). Returns the callbacks
    and the logger; keep the callbacks alive as long as the instance. Copy
    `componentEnvironment` into hand-made callbacks that should record into
    the same list."""
    key = next(_KEYS)
    _RECORDERS[key] = messages
    cb = fmi2CallbackFunctions()
    cb.logger = LOGGER
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(lambda n, s: None)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(lambda p: None)
    cb.componentEnvironment = key
    addLoggerProxy(byref(cb))
    return cb, LOGGER


class RecordingSlave:
    """An fmpy FMU2Slave whose logger records (status, category, message)
    into `self.messages`, with raw ctypes calls that return the fmi2Status
    instead of raising (fmpy's wrappers raise on anything but fmi2OK, and
    the tests of errors need the status itself). The tests of each unit
    subclass it with their own initialisation and output sets."""

    def __init__(self, unzipdir, guid, model_identifier, name="inst"):
        self.unzipdir = unzipdir
        self.messages = []
        self.cb, self._log = recording_callbacks(self.messages)
        self.fmu = FMU2Slave(
            guid=guid,
            unzipDirectory=unzipdir,
            modelIdentifier=model_identifier,
            instanceName=name,
        )
        self.dll = self.fmu.dll
        self.c = None

    def instantiate(self, logging_on=False):
        self.fmu.instantiate(callbacks=self.cb, loggingOn=logging_on)
        self.c = self.fmu.component

    def raw(self, name, argtypes, *args, restype=c_int):
        """The exported C function `name` called with `args`; its status."""
        f = getattr(self.dll, name)
        f.argtypes = argtypes
        f.restype = restype
        return f(*args)

    def simple(self, name):
        """A call whose only argument is the component."""
        return self.raw(name, [c_void_p], self.c)

    def do_step(self, t, h):
        return self.raw("fmi2DoStep", [c_void_p, c_double, c_double, c_int], self.c, t, h, 1)

    def set_real(self, vr, value):
        return self.raw(
            "fmi2SetReal",
            [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_double)],
            self.c,
            (c_uint * 1)(vr),
            1,
            (c_double * 1)(value),
        )

    def set_integer(self, vr, value):
        return self.raw(
            "fmi2SetInteger",
            [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_int)],
            self.c,
            (c_uint * 1)(vr),
            1,
            (c_int * 1)(value),
        )

    def get_real(self, vr):
        """(status, value) of one Real."""
        out = (c_double * 1)()
        st = self.raw(
            "fmi2GetReal", [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_double)], self.c, (c_uint * 1)(vr), 1, out
        )
        return st, out[0]

    def exit_init_status(self):
        return self.simple("fmi2ExitInitializationMode")

    def at_status(self, status):
        """The messages logged with exactly this status."""
        return [m for s, _, m in self.messages if s == status]

    def errors(self):
        """The messages logged as fmi2Error or worse."""
        return [m for s, _, m in self.messages if s >= 3]

    def free(self):
        self.fmu.freeInstance()
