"""Confining a locally evaluated agent's process with Landlock, so it cannot read the dataset or the results.

Landlock (Linux 5.13+) lets an unprivileged process give up file access for itself and its children, for
good. It grants by allow-list, so :func:`confine` grants full access to every file tree *beside* the
denied folders: for ``/data/ds`` that is every entry of ``/`` except ``data``, and every entry of ``/data``
except ``ds``; symbolic links are not granted (``pytest-current -> pytest-39`` would grant its target, the
denied folder's ancestor). The agent keeps its Python, its packages, ``/tmp`` and its own files; an ``open`` of anything
under a denied folder fails with ``PermissionError``, whatever path leads there (``/proc/PID/fd``,
``/proc/PID/root``, a relative path). A confined process also cannot ptrace the evaluator.

Where the kernel lacks Landlock (or a seccomp policy forbids it) the evaluation runs unconfined and the
metadata says ``none (<the kernel's reason>)``: hosted evaluation (``shopvrb2 serve``) is the guarantee.
"""

from __future__ import annotations

import ctypes
import errno
import os
from pathlib import Path

_SYS_CREATE_RULESET, _SYS_ADD_RULE, _SYS_RESTRICT_SELF = 444, 445, 446  # the same on x86-64 and arm64
_CREATE_RULESET_VERSION = 1 << 0
_RULE_PATH_BENEATH = 1
_PR_SET_NO_NEW_PRIVS = 38
_O_PATH = 0o10000000
# filesystem rights by the Landlock ABI that introduced them: 13 in ABI 1, REFER (2), TRUNCATE (3), IOCTL_DEV (5)
_ACCESS_BITS = {1: 13, 2: 14, 3: 15, 4: 15, 5: 16}


class _RulesetAttr(ctypes.Structure):
    _fields_ = [("handled_access_fs", ctypes.c_uint64)]


class _PathBeneathAttr(ctypes.Structure):
    _pack_ = 1
    _fields_ = [("allowed_access", ctypes.c_uint64), ("parent_fd", ctypes.c_int32)]


def _libc():
    return ctypes.CDLL(None, use_errno=True)


def landlock_abi() -> int:
    """The kernel's Landlock ABI version (0: none)."""
    try:
        version = _libc().syscall(_SYS_CREATE_RULESET, None, ctypes.c_size_t(0), ctypes.c_uint32(_CREATE_RULESET_VERSION))
    except (OSError, AttributeError):
        return 0
    return max(0, int(version))


def sandbox_unavailable() -> str:
    """'' when :func:`confine` works here, else the kernel's reason in words."""
    if os.uname().sysname != "Linux":
        return f"Landlock is Linux-only ({os.uname().sysname})"
    try:
        version = _libc().syscall(_SYS_CREATE_RULESET, None, ctypes.c_size_t(0), ctypes.c_uint32(_CREATE_RULESET_VERSION))
    except (OSError, AttributeError) as exc:
        return f"no syscall interface ({exc})"
    if version < 0:
        code = ctypes.get_errno()
        if code == errno.ENOSYS:
            return "the kernel has no Landlock (ENOSYS: built without CONFIG_SECURITY_LANDLOCK)"
        if code == errno.EOPNOTSUPP:
            return "Landlock is disabled at boot (EOPNOTSUPP: add landlock to the lsm= kernel parameter)"
        return f"landlock_create_ruleset failed: {os.strerror(code)}"
    return ""


def allowed_roots(denied: list[Path]) -> list[Path]:
    """The file trees beside ``denied``: their union is everything except the denied folders."""
    denied = [Path(os.path.realpath(d)) for d in denied]
    on_path = {a for d in denied for a in (d, *d.parents)}
    allowed, frontier = [], {Path("/")}
    while frontier:
        parent = frontier.pop()
        try:
            children = [parent / name for name in os.listdir(parent)]
        except OSError:
            continue
        for child in children:
            if child in denied:
                continue
            if child in on_path:
                frontier.add(child)
            else:
                allowed.append(child)
    return sorted(allowed)


def confine(denied: list[str | Path]) -> None:
    """Forbid this process (and its children) every access under ``denied``; raise ``OSError`` if the kernel
    refuses (see :func:`sandbox_unavailable`)."""
    libc = _libc()
    abi = landlock_abi()
    if abi < 1:
        raise OSError(sandbox_unavailable() or "Landlock is unavailable")
    handled = (1 << _ACCESS_BITS.get(abi, 16)) - 1
    attr = _RulesetAttr(handled)
    ruleset = libc.syscall(_SYS_CREATE_RULESET, ctypes.byref(attr), ctypes.c_size_t(ctypes.sizeof(attr)), ctypes.c_uint32(0))
    if ruleset < 0:
        raise OSError(ctypes.get_errno(), "landlock_create_ruleset failed")
    try:
        for root in allowed_roots([Path(d) for d in denied]):
            if os.path.islink(root):
                continue  # granting a link would grant its target, which may hold a denied folder
            try:
                fd = os.open(root, _O_PATH | os.O_CLOEXEC | os.O_NOFOLLOW)
            except OSError:
                continue  # vanished
            try:
                is_dir = os.path.isdir(root)
                # a file may only be granted file rights (execute, write, read, truncate, ioctl_dev)
                rights = handled if is_dir else handled & (0b111 | (1 << 14) | (1 << 15))
                rule = _PathBeneathAttr(rights, fd)
                if libc.syscall(_SYS_ADD_RULE, ctypes.c_int(ruleset), ctypes.c_int(_RULE_PATH_BENEATH),
                                ctypes.byref(rule), ctypes.c_uint32(0)) < 0:
                    raise OSError(ctypes.get_errno(), f"landlock_add_rule failed for {root}")
            finally:
                os.close(fd)
        if libc.prctl(_PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0) < 0:
            raise OSError(ctypes.get_errno(), "prctl(PR_SET_NO_NEW_PRIVS) failed")
        if libc.syscall(_SYS_RESTRICT_SELF, ctypes.c_int(ruleset), ctypes.c_uint32(0)) < 0:
            raise OSError(ctypes.get_errno(), "landlock_restrict_self failed")
    finally:
        os.close(ruleset)
