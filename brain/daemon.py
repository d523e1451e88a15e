"""``brain run``: the robot brain as a long-running service.

One poll loop (the Brain's cycle) on the main thread. The control socket's thread
only validates requests and queues them; the loop picks them up between cycles, so
no command ever races the Brain. SIGTERM/SIGINT only set a flag; the loop then
stops the motors, flushes Memory, closes the port and returns exit status 0.
systemd hears READY once the robot is connected and a WATCHDOG ping every half
watchdog interval while the loop lives (``WatchdogPinger``, on the daemon's clock).
A daemon serves people, so it always runs on wall-clock time, the simulator included
(simulated time is for ``brain demo`` and ``--standalone`` runs).

Every command goes through the same session methods the standalone commands use
(``RobotSession.navigate``, ``teleop_key``, ...); what can take long (loading a
model, planning its goal) runs on the session's worker thread, so the loop keeps
its period.
"""

from __future__ import annotations

import logging
import queue
import threading
from dataclasses import dataclass, field

from brain.config import BrainConfig
from brain.control import ControlServer
from brain.session import RobotSession
from brain.signals import ShutdownSignals
from brain.systemd import SystemdNotifier, WatchdogPinger
from memory.clock import Clock, RealClock

log = logging.getLogger("brain.daemon")

_REPLY_TIMEOUT_S = 2.0  # [s, wall clock] the socket thread waits this long for the loop (the client waits 5 s)


@dataclass
class QueuedCommand:
    request: dict
    done: threading.Event = field(default_factory=threading.Event)
    reply: dict | None = None


class BrainDaemon:
    def __init__(self, config: BrainConfig, session: RobotSession | None = None,
                 notifier: SystemdNotifier | None = None, clock: Clock | None = None) -> None:
        """``clock``: wall-clock time (default: a ``RealClock``): the session it
        builds and the watchdog's pings go by it (systemd counts real seconds)."""
        self.config = config
        self.session = session
        self.clock = clock or RealClock()
        self.notifier = notifier or SystemdNotifier()
        self.watchdog = WatchdogPinger(self.notifier, self.clock)
        self._commands: queue.Queue[QueuedCommand] = queue.Queue()
        self._quit = False

    # -- the socket thread's side ----------------------------------------------------
    def handle(self, request: dict) -> dict:
        """Called on the control socket's thread with a validated request."""
        if request["command"] == "status":
            return {"ok": True, "result": self._status()}
        command = QueuedCommand(request)
        self._commands.put(command)
        self.session.clock.notify()
        if not command.done.wait(_REPLY_TIMEOUT_S):
            return {"ok": False, "error": "the brain loop did not take the command in time", "code": "busy"}
        return command.reply

    def _status(self) -> dict:
        status = self.session.status()
        status["pose"] = list(status["pose"]) if status["pose"] else None
        status["sonar"] = {str(k): v for k, v in (status["sonar"] or {}).items()}
        return status

    # -- the loop's side -----------------------------------------------------------
    def _execute(self, request: dict) -> dict:
        session = self.session
        name = request["command"]
        if name == "stop":
            session.stop_mode()
            return {"mode": "idle"}
        if name == "train" and request.get("mode", "auto") == "auto":
            explore = session.start_training(int(request.get("steps", 100)), request.get("dataset"))
            return {"mode": "training", "steps": explore.steps, "dataset": str(session.recorder.folder)}
        if name == "train":
            session.start_teleop(record=True, dataset=request.get("dataset"))
            return {"mode": "teleop", "recording": True, "dataset": str(session.recorder.folder)}
        if name == "navigate":
            started = session.navigate(request["goal"], request.get("model"), request.get("planner"),
                                       in_background=True)
            if started.notice:
                log.warning("%s", started.notice)
            reply = {"mode": "testing", "goal": request["goal"], "model": str(started.model_folder)}
            return {**reply, "notice": started.notice} if started.notice else reply
        if name == "teleop":
            return session.teleop_key(request["key"])
        raise ValueError(f"unknown command {name!r}")

    def control_commands(self) -> None:
        """The daemon's stage of the Brain's cycle: the queued commands, then the
        watchdog's ping when due."""
        self._drain_commands()
        self.watchdog.poll()

    def _drain_commands(self) -> None:
        while True:
            try:
                command = self._commands.get_nowait()
            except queue.Empty:
                return
            try:
                command.reply = {"ok": True, "result": self._execute(command.request)}
            except Exception as exc:  # a failed command must not take the daemon down
                log.warning("command %s failed: %s", command.request.get("command"), exc)
                command.reply = {"ok": False, "error": str(exc), "code": "failed"}
            command.done.set()

    def run(self) -> int:
        # The socket is this daemon's single-instance lock: claim it before the port
        # (or the memory log) is touched, or a second ``brain run`` would CLOSE the
        # first one's robot session before finding it in use.
        server = ControlServer(self.config.daemon.socket, self.handle).claim()
        try:
            if self.session is None:
                self.session = RobotSession(self.config, clock=self.clock, log_memory=True)
            self._run_session(self.session, server)
        finally:
            server.close()
        return 0

    def _run_session(self, session: RobotSession, server: ControlServer) -> None:
        with ShutdownSignals(wake=lambda: session.brain.request_stop() if session.brain else None) as signals:
            try:
                session.open()
            except BaseException:
                session.close()  # whatever did open (the port, the camera) is released
                raise
            server.start()
            self.notifier.ready()
            self.notifier.status(f"connected to {self.config.robot.port}")
            log.info("robot-brain running; control socket %s", self.config.daemon.socket)
            try:
                with session.clock.participant(), session.clock.on_one_cpu():
                    session.brain.run(until=lambda: signals.requested or self._quit,
                                      on_cycle=self.control_commands)
            finally:
                self.notifier.stopping()
                server.close()
                session.close()
        log.info("robot-brain stopped (%s)", signals.signal_name or "quit")
