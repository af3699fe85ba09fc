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
from ctypes import byref

from fmpy.fmi2 import (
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
