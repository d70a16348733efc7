# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""What a redelta process sets up before rclpy starts (no rclpy import here): its Fast DDS
profile, (Linux) the signal that ends it when its parent dies, and a stack dump on request.

- **Fast DDS profile.** :data:`PROFILE` (fastdds_profile.xml, installed with this package) is
  the ``FASTRTPS_DEFAULT_PROFILES_FILE`` of every node (:func:`redelta_nodes.common.init_ros`)
  and runner (``redelta_bringup.processes.runner_environment``) unless a profiles file is
  set already: user data over UDPv4 (no reader announces a shared-memory locator), and a
  participant that stops announcing itself forgotten after 2 s instead of Fast DDS's 20 s.
  A node killed with SIGKILL announces nothing; its restarted successor takes the same UDP
  ports and shared-memory port ids, and while the dead participant was still known beside
  it, or while data went through shared memory, restarted nodes at times got nothing from
  their peers and writers blocked in publish() (docs/robustness.md, "Every restart
  reconnects").  With ROS_AUTOMATIC_DISCOVERY_RANGE LOCALHOST, rmw_fastrtps chooses the
  transports itself (shared memory and UDPv4), so FASTDDS_BUILTIN_TRANSPORTS has no effect
  there; the locators are what a profile can choose.
- **Parent death.** :func:`parent_death_preexec` is a ``preexec_fn`` for subprocess that sets
  the child's parent-death signal (``prctl(PR_SET_PDEATHSIG)``), so the child ends when its
  runner does, even when the runner is killed with SIGKILL.  Linux sends it when the *thread*
  that forked the child ends: fork from the main thread or from one that lives as long as
  the process.  A process started further down (by a shell a runner started) sets it on
  itself when :data:`DIE_WITH_PARENT` is ``1`` in its environment (:func:`prepare_process`).
- **Where is it stuck.** :data:`STACK_DUMP_SIGNAL` (SIGUSR1) writes the Python stack of every
  thread to stderr (:mod:`faulthandler`): a runner whose child does not stop on SIGINT asks
  for it before the SIGKILL, so that the child's log says where it hung.
"""

import ctypes
import faulthandler
import os
import signal
import sys
from pathlib import Path

PROFILE = Path(__file__).resolve().with_name('fastdds_profile.xml')
PROFILE_VARIABLE = 'FASTRTPS_DEFAULT_PROFILES_FILE'     # the name Fast DDS 2.x reads
DIE_WITH_PARENT = 'REDELTA_DIE_WITH_PARENT'
STACK_DUMP_SIGNAL = getattr(signal, 'SIGUSR1', None)
PR_SET_PDEATHSIG = 1


def _libc():
    """The C library (for prctl) on Linux, else None."""
    if not sys.platform.startswith('linux'):
        return None
    try:
        return ctypes.CDLL(None, use_errno=True)
    except OSError:
        return None


# loaded once here: a forked child calls it before exec and should do as little as it can
_LIBC = _libc()


def set_default_profile(env=None):
    """Set ``FASTRTPS_DEFAULT_PROFILES_FILE`` to PROFILE in ``env`` (default os.environ)
    unless a profiles file is set already; returns ``env``.
    """
    env = os.environ if env is None else env
    if not env.get(PROFILE_VARIABLE):
        env[PROFILE_VARIABLE] = str(PROFILE)
    return env


# Fast DDS's own participant defaults spelled out (lease 20 s, announcements every 3 s): what
# a process gets without PROFILE, for a comparison (an unset variable would let a node load
# PROFILE)
FASTDDS_DEFAULTS = """<?xml version="1.0" encoding="UTF-8" ?>
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"><profiles>
  <participant profile_name="fastdds_defaults" is_default_profile="true"><rtps><builtin>
    <discovery_config><leaseDuration><sec>20</sec></leaseDuration>
      <leaseAnnouncement><sec>3</sec></leaseAnnouncement></discovery_config>
  </builtin></rtps></participant>
</profiles></dds>
"""


def fastdds_defaults_environment(env, folder):
    """``env`` with FASTDDS_DEFAULTS (written to ``folder``) as its profiles file: processes
    started with it run under Fast DDS's own defaults instead of PROFILE.
    """
    path = Path(folder) / 'fastdds_defaults.xml'
    path.write_text(FASTDDS_DEFAULTS)
    return dict(env, **{PROFILE_VARIABLE: str(path)})


def set_parent_death_signal(signum=signal.SIGKILL, parent=None):
    """Have the kernel send ``signum`` to this process when its parent dies; ``parent``: the
    pid the parent had, if known: when it is gone already (the process was re-parented before
    this call), the signal comes at once.  Returns whether it is set (False off Linux).
    """
    if _LIBC is None or _LIBC.prctl(PR_SET_PDEATHSIG, int(signum), 0, 0, 0) != 0:
        return False
    if parent is not None and os.getppid() != parent:
        os.kill(os.getpid(), signum)
    return True


def parent_death_preexec(signum=signal.SIGKILL):
    """A subprocess ``preexec_fn`` that sets ``signum`` as the child's parent-death signal,
    or None where there is none (not Linux).
    """
    if _LIBC is None:
        return None
    parent = os.getpid()
    return lambda: set_parent_death_signal(signum, parent)


def prepare_process(env=None):
    """Before rclpy starts in a node process: the default Fast DDS profile, the stack dump on
    STACK_DUMP_SIGNAL, and the parent-death signal if ``DIE_WITH_PARENT`` is ``1`` in ``env``
    (default os.environ).
    """
    env = os.environ if env is None else env
    set_default_profile(env)
    if STACK_DUMP_SIGNAL is not None:
        faulthandler.register(STACK_DUMP_SIGNAL, all_threads=True)
    if env.get(DIE_WITH_PARENT) == '1':
        set_parent_death_signal()
