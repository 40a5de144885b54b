"""spacehil's flight-software SDK for Python: join a spacehil run as its flight software.

A thin ctypes layer over the SDK's C library (libspacehil_fsw, installed by
scripts/install_sdk.sh); iceoryx2 stays inside the library. One `Run` per process:

    import spacehil_fsw as fsw

    with fsw.Run() as run:                  # the run id from SPACEHIL_RUN_ID
        hello = run.handshake()
        for m in run.measurements():        # until the plant ends the run
            if m.header.tick == hello.ticks:
                continue                    # the last measurement needs no command
            run.command.joint_effort[0] = ...
            run.send_command(run.command)
    sys.exit(0 if run.end.reason == fsw.EndReason.COMPLETED else 1)

The library is found, in order: the `library` argument, $SPACEHIL_FSW_LIB (a path to
libspacehil_fsw.so), pkg-config's libdir for spacehil_fsw (PKG_CONFIG_PATH=PREFIX/lib/pkgconfig),
then the system's loader path. Message layouts come from `spacehil_fsw.messages`, generated
from the same declaration as the C header; importing this package loads no library.
"""

import ctypes
import ctypes.util
import os
import shutil
import subprocess

from . import messages
from .messages import (  # noqa: F401 (re-exported)
    Command,
    End,
    EndReason,
    Hello,
    Measurement,
    Telemetry,
)

__version__ = "1.0.0"

OK = 0
TIMEOUT = 0
MEASUREMENT = 1
END = 2
DEFAULT_TIMEOUT = 0xFFFFFFFF
"""timeout_ms meaning the protocol's own bound (the handshake's 60 s, then the plant's)."""

ERRORS = {
    -1: "argument",
    -2: "transport",
    -3: "mismatch",
    -4: "peer",
    -5: "state",
    -6: "internal",
}
"""The SDK's error codes (SPACEHIL_FSW_ERR_* in spacehil_fsw.h) by what they mean."""


class Error(Exception):
    """A failed SDK call: `code` is SPACEHIL_FSW_ERR_*, `kind` its name, the text why."""

    def __init__(self, code, text):
        self.code = code
        self.kind = ERRORS.get(code, "unknown")
        super().__init__(f"{text} (spacehil_fsw error {code}: {self.kind})")


def _candidates(library):
    if library:
        yield library
    env = os.environ.get("SPACEHIL_FSW_LIB")
    if env:
        yield env
    if shutil.which("pkg-config"):
        got = subprocess.run(
            ["pkg-config", "--variable=libdir", "spacehil_fsw"],
            capture_output=True,
            text=True,
            check=False,
        )
        if got.returncode == 0 and got.stdout.strip():
            yield os.path.join(got.stdout.strip(), "libspacehil_fsw.so")
    found = ctypes.util.find_library("spacehil_fsw")
    if found:
        yield found


def load(library=None):
    """Loads libspacehil_fsw (see the module doc for where it looks) and checks that it
    speaks the layouts of `messages`."""
    tried = []
    for path in _candidates(library):
        try:
            lib = ctypes.CDLL(path)
            break
        except OSError as e:
            tried.append(f"{path}: {e}")
    else:
        raise Error(
            -1,
            "libspacehil_fsw not found (tried: "
            + ("; ".join(tried) or "nothing")
            + "); install the SDK with scripts/install_sdk.sh PREFIX, then set "
            "SPACEHIL_FSW_LIB=PREFIX/lib/libspacehil_fsw.so or PKG_CONFIG_PATH=PREFIX/lib/pkgconfig",
        )
    handle = ctypes.c_void_p
    signatures = {
        "spacehil_fsw_version": (ctypes.c_uint32, []),
        "spacehil_fsw_version_string": (ctypes.c_char_p, []),
        "spacehil_fsw_interface_version": (ctypes.c_uint32, []),
        "spacehil_fsw_layout_hash": (ctypes.c_uint64, []),
        "spacehil_fsw_open": (ctypes.c_int32, [ctypes.POINTER(handle), ctypes.c_char_p]),
        "spacehil_fsw_handshake": (
            ctypes.c_int32,
            [handle, ctypes.POINTER(Hello), ctypes.c_uint32],
        ),
        "spacehil_fsw_next": (
            ctypes.c_int32,
            [handle, ctypes.POINTER(Measurement), ctypes.POINTER(End), ctypes.c_uint32],
        ),
        "spacehil_fsw_send_command": (ctypes.c_int32, [handle, ctypes.POINTER(Command)]),
        "spacehil_fsw_send_telemetry": (ctypes.c_int32, [handle, ctypes.POINTER(Telemetry)]),
        "spacehil_fsw_last_error": (ctypes.c_char_p, [handle]),
        "spacehil_fsw_close": (None, [handle]),
    }
    for name, (restype, argtypes) in signatures.items():
        fn = getattr(lib, name)
        fn.restype, fn.argtypes = restype, argtypes
    if lib.spacehil_fsw_version() >> 16 != 1:
        raise Error(-3, f"{path} is SDK {lib.spacehil_fsw_version_string().decode()}; "
                    f"this package is {__version__} (major versions must agree)")
    if lib.spacehil_fsw_layout_hash() != messages.LAYOUT_HASH:
        raise Error(
            -3,
            f"{path} speaks interface {lib.spacehil_fsw_interface_version()} "
            f"(layout 0x{lib.spacehil_fsw_layout_hash():016x}), this package "
            f"{messages.INTERFACE_VERSION} (layout 0x{messages.LAYOUT_HASH:016x}): "
            "install the package and the library from the same checkout",
        )
    return lib


def text(raw):
    """A NUL-padded name or text field (End.text, Hello.joint_names[i]) as a str."""
    return bytes(raw).split(b"\0", 1)[0].decode("utf-8", "replace")


class Run:
    """A connection to one run as its flight software (one per process, one thread at a
    time). The messages it returns are its own buffers, overwritten by the next call:
    copy what you keep (`Measurement.from_buffer_copy(m)`)."""

    def __init__(self, run_id=None, library=None):
        self._lib = load(library)
        self._h = ctypes.c_void_p()
        self.hello = Hello()
        self.measurement = Measurement()
        self.end = None
        """The End that closed the run, once `next` returned it."""
        self.command = Command()
        """A zeroed Command to fill and send (the SDK stamps its header)."""
        self._end = End()
        arg = run_id.encode() if run_id is not None else None
        code = self._lib.spacehil_fsw_open(ctypes.byref(self._h), arg)
        if code != OK:
            error = Error(code, self._error())
            self.close()
            raise error

    def _error(self):
        raw = self._lib.spacehil_fsw_last_error(self._h)
        return raw.decode("utf-8", "replace") if raw else ""

    def _check(self, code):
        if code < 0:
            raise Error(code, self._error())
        return code

    @staticmethod
    def _timeout(timeout_ms):
        return DEFAULT_TIMEOUT if timeout_ms is None else int(timeout_ms)

    def handshake(self, timeout_ms=None):
        """Waits for the plant's Hello, checks it and answers Ready; returns the Hello."""
        self._check(self._lib.spacehil_fsw_handshake(
            self._h, ctypes.byref(self.hello), self._timeout(timeout_ms)))
        return self.hello

    def next(self, timeout_ms=None):
        """The plant's next message: a Measurement, the End (the run is over: exit), or None
        when an explicit `timeout_ms` passed with the plant alive. Raises Error when the
        plant died or stalled."""
        got = self._check(self._lib.spacehil_fsw_next(
            self._h, ctypes.byref(self.measurement), ctypes.byref(self._end),
            self._timeout(timeout_ms)))
        if got == MEASUREMENT:
            return self.measurement
        if got == END:
            self.end = self._end
            return self.end
        return None

    def measurements(self):
        """Every Measurement until the End (then in `self.end`)."""
        while True:
            got = self.next()
            if isinstance(got, End):
                return
            yield got

    def send_command(self, command):
        """Sends the command for the last measurement."""
        self._check(self._lib.spacehil_fsw_send_command(self._h, ctypes.byref(command)))

    def send_telemetry(self, telemetry):
        """Sends telemetry for the last measurement's tick (before that tick's command)."""
        self._check(self._lib.spacehil_fsw_send_telemetry(self._h, ctypes.byref(telemetry)))

    def close(self):
        """Leaves the run (also on `with` exit)."""
        if self._h:
            self._lib.spacehil_fsw_close(self._h)
            self._h = ctypes.c_void_p()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def __del__(self):
        if getattr(self, "_h", None):
            self.close()
