"""Shared by the fmpy tests of tests/fmu: callbacks whose logger records."""

from ctypes import byref

from fmpy.fmi2 import (
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.logging import addLoggerProxy


def recording_callbacks(messages):
    """fmi2CallbackFunctions whose logger appends (status, category, message)
    to `messages` (fmpy formats the variadic message). Returns the callbacks
    and the logger; keep both alive as long as the instance."""

    def log(env, instance, status, category, message):
        messages.append((status, category.decode(), message.decode()))

    logger = fmi2CallbackLoggerTYPE(log)
    cb = fmi2CallbackFunctions()
    cb.logger = logger
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(lambda n, s: None)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(lambda p: None)
    addLoggerProxy(byref(cb))
    return cb, logger
