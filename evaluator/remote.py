"""The agent protocol over ZMQ: an agent in another process, environment or machine.

``serve(spec, endpoint)`` hosts an agent behind a ROUTER socket (``shopvrb2 serve my_agent --port 5555``);
each connected evaluation worker gets its own agent instance. :class:`RemoteAgent` is the evaluator's side:
one DEALER socket, one request at a time, each with an id and a deadline, so a hung agent becomes
``agent_timeout`` and a late reply is never taken for the next one. :class:`AgentProcess` runs an agent in
a child process over the same protocol (``ipc://``): the default isolation of ``shopvrb2 evaluate``.

Messages are multipart: a JSON header ``{"id", "method", "payload"}`` (``reset`` → :class:`EpisodeInfo`,
``act`` → :class:`Observation` without its images) and, for ``act`` on the vision track, the RGB and depth
PNG bytes as two more frames. Replies: ``{"id", "ok": true, "action": {...}}`` or ``{"id", "ok": false,
"error": "..."}``.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import tempfile
import time
import uuid
from typing import Any

import zmq

from shopvrb2.evaluator.codes import ExitCode
from shopvrb2.evaluator.loading import AgentLoadError, load_agent_factory
from shopvrb2.evaluator.runner import AgentFailure, crash_detail
from shopvrb2.records import AgentAction, EpisodeInfo, Observation

RESET_TIMEOUT = 120.0  # s: a reset may load a model
POLL_SECONDS = 0.1
PROBE_TIMEOUT = 10.0  # s: how long `evaluate tcp://...` waits for a server before it gives up


def _encode_reply(out: Any) -> Any:
    if isinstance(out, AgentAction):
        return out.model_dump(mode="json")
    try:
        json.dumps(out)
        return out
    except (TypeError, ValueError):
        return f"not JSON-serialisable: {type(out).__name__} {repr(out)[:120]}"


def serve(spec: str, endpoint: str, parent_pid: int | None = None, deny: tuple[str, ...] = (),
          on_scores=None) -> None:
    """Host the agent ``spec`` on ``endpoint`` (e.g. ``tcp://*:5555``) until a ``stop`` message arrives (or,
    with ``parent_pid``, until that process is gone: a child agent never outlives its evaluator). With
    ``deny``, the process first confines itself (Landlock) so it cannot read those folders. ``on_scores`` is
    called with the per-family aggregate scores a hosted evaluation sends at its end."""
    if deny:
        _confine(deny, endpoint)
    factory = load_agent_factory(spec)
    context = zmq.Context()
    socket = context.socket(zmq.ROUTER)
    socket.setsockopt(zmq.LINGER, 0)
    socket.bind(endpoint)
    agents: dict[bytes, object] = {}
    try:
        while True:
            if not socket.poll(1000):
                if parent_pid is not None and os.getppid() != parent_pid:
                    return
                continue
            identity, header, *blobs = socket.recv_multipart()
            message = json.loads(header)
            reply: dict[str, Any] = {"id": message.get("id"), "ok": True}
            method = message.get("method")
            if method == "stop":
                socket.send_multipart([identity, json.dumps(reply).encode()])
                return
            if method == "ping":
                socket.send_multipart([identity, json.dumps(reply).encode()])
                continue
            try:
                if method == "reset":
                    agent = agents.get(identity) or agents.setdefault(identity, factory())
                    agent.reset(EpisodeInfo.model_validate(message["payload"]))
                elif method == "act":
                    images = dict(zip(("rgb", "depth"), blobs, strict=False))
                    reply["action"] = _encode_reply(agents[identity].act(Observation.model_validate({**message["payload"], **images})))
                elif method == "close":
                    agents.pop(identity, None)
                elif method == "scores":
                    if on_scores is not None:
                        on_scores(message["payload"])
                else:
                    reply = {"id": message.get("id"), "ok": False, "error": f"unknown method {method!r}"}
            except Exception as exc:  # the agent's bug travels back as an error reply
                reply = {"id": message.get("id"), "ok": False, "error": crash_detail(exc)}
            socket.send_multipart([identity, json.dumps(reply).encode()])
    finally:
        socket.close()
        context.term()


def check_server(endpoint: str, timeout: float = PROBE_TIMEOUT) -> None:
    """Raise :class:`AgentLoadError` in one line unless an agent server answers on ``endpoint`` within
    ``timeout`` seconds (ZMQ connects lazily, so without this an absent server shows only as timeouts)."""
    link = RemoteAgent(endpoint, timeout)
    try:
        link._call("ping", None, (), timeout)
    except AgentFailure as failure:
        if failure.code == ExitCode.AGENT_TIMEOUT:
            port = endpoint.rpartition(":")[2]
            raise AgentLoadError(f"no agent server answers at {endpoint} (waited {timeout:g} s); start one with "
                                 f"'shopvrb2 serve AGENT --port {port}', or check the host and port") from None
        # an error reply (an older server without 'ping') still proves the server is there
    finally:
        link.close()


def _confine(deny: tuple[str, ...], endpoint: str) -> None:
    """Landlock this agent process; new temporary files go beside its socket (a granted folder)."""
    from shopvrb2.evaluator.sandbox import confine

    private_tmp = os.path.dirname(endpoint.removeprefix("ipc://"))
    os.environ["TMPDIR"] = private_tmp
    tempfile.tempdir = private_tmp
    confine(list(deny))


class RemoteAgent:
    """The evaluator's end of a ZMQ agent (see the module docstring)."""

    def __init__(self, endpoint: str, call_timeout: float = 10.0, process: multiprocessing.Process | None = None) -> None:
        self.endpoint, self.call_timeout, self.process = endpoint, call_timeout, process
        self._context = zmq.Context()
        self._socket = self._context.socket(zmq.DEALER)
        self._socket.setsockopt(zmq.LINGER, 0)
        self._socket.connect(endpoint)
        self._id = 0
        self.calls = 0

    def reset(self, episode: EpisodeInfo) -> None:
        self._call("reset", episode.model_dump(mode="json"), (), max(self.call_timeout, RESET_TIMEOUT))

    def act(self, observation: Observation) -> Any:
        blobs = (observation.rgb, observation.depth) if observation.track == "vision" else ()
        payload = observation.model_dump(mode="json", exclude={"rgb", "depth"})
        return self._call("act", payload, blobs, self.call_timeout)["action"]

    def send_scores(self, scores: dict) -> None:
        """Hand the participant the aggregate scores of a hosted evaluation (per family, nothing per episode)."""
        self._call("scores", scores, (), 10.0)

    def stop(self) -> None:
        """Ask the server to exit (best effort)."""
        try:
            self._call("stop", None, (), 5.0)
        except AgentFailure:
            pass

    def close(self) -> None:
        self._socket.close()
        self._context.term()

    def _call(self, method: str, payload, blobs, timeout: float) -> dict:
        self._id += 1
        self.calls += 1
        header = json.dumps({"id": self._id, "method": method, "payload": payload}).encode()
        self._socket.send_multipart([header, *blobs])
        deadline = time.monotonic() + timeout
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise AgentFailure(ExitCode.AGENT_TIMEOUT, f"{method}: no reply within {timeout:g} s")
            if self._socket.poll(int(min(remaining, POLL_SECONDS) * 1000) + 1):
                reply = json.loads(self._socket.recv_multipart()[0])
                if reply.get("id") != self._id:
                    continue  # a late reply to a call that already timed out
                if not reply.get("ok"):
                    raise AgentFailure(ExitCode.AGENT_CRASH, reply.get("error", "the agent failed"))
                return reply
            if self.process is not None and not self.process.is_alive():
                raise AgentFailure(ExitCode.AGENT_CRASH, f"the agent process died (exit code {self.process.exitcode})")


class AgentProcess:
    """An agent in its own child process (spawned, so it shares no state with the simulator), behind
    :class:`RemoteAgent`. After a timeout or a death the process is replaced at the next episode."""

    def __init__(self, spec: str, call_timeout: float = 10.0, deny: tuple[str, ...] = ()) -> None:
        self.spec, self.call_timeout, self.deny = spec, call_timeout, tuple(deny)
        self._link: RemoteAgent | None = None
        self._socket_dir = tempfile.mkdtemp(prefix="shopvrb2-agent-")

    def _start(self) -> RemoteAgent:
        endpoint = f"ipc://{os.path.join(self._socket_dir, uuid.uuid4().hex[:8])}.sock"
        process = multiprocessing.get_context("spawn").Process(target=serve, daemon=True,
                                                               args=(self.spec, endpoint, os.getpid(), self.deny))
        process.start()
        return RemoteAgent(endpoint, self.call_timeout, process)

    def reset(self, episode: EpisodeInfo) -> None:
        if self._link is None or not self._link.process.is_alive():
            self._shutdown()
            self._link = self._start()
        self._guard(self._link.reset, episode)

    def act(self, observation: Observation) -> Any:
        return self._guard(self._link.act, observation)

    def _guard(self, method, arg):
        try:
            return method(arg)
        except AgentFailure as failure:
            if failure.code == ExitCode.AGENT_TIMEOUT:
                self._shutdown()  # a hung agent is killed; the next episode gets a fresh one
            raise

    def _shutdown(self) -> None:
        if self._link is None:
            return
        link, self._link = self._link, None
        if link.process.is_alive():
            link.process.kill()
        link.process.join(5)
        link.close()

    def close(self) -> None:
        if self._link is not None and self._link.process.is_alive():
            self._link.stop()
        self._shutdown()
        try:
            os.rmdir(self._socket_dir)
        except OSError:
            pass
