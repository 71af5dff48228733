"""`GroundStationApp`: the terminal ground station (Textual).

One `Session` is injected; a worker opens its links and sends the widgets a snapshot
of every vehicle each tick (`FleetUpdated`). Commands run in workers, ask before
destructive actions, and report their ACK in the messages panel.
"""

import asyncio
from pathlib import Path

from textual import work
from textual.app import App, SystemCommand
from textual.binding import Binding
from textual.reactive import var

from gcs.app.capture import save_captures
from gcs.app.messages import FleetUpdated, LinkOpened
from gcs.app.screens.confirm_arm import ConfirmScreen
from gcs.app.screens.fly import FlyScreen
from gcs.app.screens.help import HelpScreen
from gcs.app.screens.logs import LogsScreen
from gcs.app.screens.mission import MissionScreen
from gcs.app.screens.mode_select import ModeSelectScreen
from gcs.app.screens.params import ParamsScreen
from gcs.app.screens.prompt import PromptScreen
from gcs.app.screens.tune import TuneScreen
from gcs.app.session import Session, in_flight
from gcs.app.validation import parse_go_to, parse_number

__all__ = ["GroundStationApp", "run_app"]


class GroundStationApp(App):
    """The ground station.

    Parameters
    ----------
    session : Session
        The link to the vehicles (its links are opened on mount, closed on exit).
    """

    CSS_PATH = Path(__file__).with_name("styles") / "app.tcss"  # also for subclasses elsewhere
    TITLE = "skyloop ground station"
    MODES = {"fly": FlyScreen, "params": ParamsScreen, "mission": MissionScreen,
             "tune": TuneScreen, "logs": LogsScreen}
    DEFAULT_MODE = "fly"
    BINDINGS = [
        Binding("f1", "switch_mode('fly')", "fly"),
        Binding("f2", "switch_mode('params')", "params"),
        Binding("f3", "switch_mode('mission')", "mission"),
        Binding("f4", "switch_mode('tune')", "tune"),
        Binding("f5", "switch_mode('logs')", "logs"),
        Binding("a", "arm", "arm"),
        Binding("A", "arm_all", "arm all", show=False),
        Binding("M", "mode_all", "mode all", show=False),
        Binding("d", "disarm", "disarm"),
        Binding("m", "mode", "mode"),
        Binding("t", "takeoff", "takeoff"),
        Binding("l", "land", "land"),
        Binding("r", "rtl", "RTL"),
        Binding("s", "mission_start", "start mission"),
        Binding("p", "mission_pause", "pause"),
        Binding("g", "go_to", "go to"),
        Binding("n", "next_vehicle", "next vehicle", show=False),
        Binding("question_mark,f12", "help", "help"),
        Binding("ctrl+s", "capture", "screenshot", show=False),
        Binding("ctrl+q", "quit", "quit"),
    ]

    # plain vars: a repainting reactive on the App would redraw the whole screen per tick
    fleet = var((), always_update=True)
    selected = var(None)

    def __init__(self, session, **kwargs):
        super().__init__(**kwargs)
        self.session = session
        self.last_report = None

    # --- link ------------------------------------------------------------------------
    def on_mount(self):
        self.link_worker()

    @work(exclusive=True, group="link")
    async def link_worker(self):
        """Open the session's links, then snapshot the fleet every tick."""
        report = await self.session.open()
        self.post_message(LinkOpened(report))
        while self.session.connected:
            self.post_message(FleetUpdated(self.session.snapshot()))
            await asyncio.sleep(self.session.tick)

    def on_link_opened(self, message):
        if not message.report.ok:
            self.notify(message.report.text, severity="error", timeout=10)

    def on_fleet_updated(self, message):
        if self.selected is None and message.views:
            self.selected = message.views[0].system_id
        self.fleet = message.views

    def select_vehicle(self, system_id):
        """Make `system_id` the vehicle the commands and panels apply to."""
        self.selected = system_id

    def selected_view(self):
        """The selected vehicle's latest view, or None."""
        return next((v for v in self.fleet if v.system_id == self.selected), None)

    def action_next_vehicle(self):
        ids = [v.system_id for v in self.fleet]
        if ids:
            i = ids.index(self.selected) if self.selected in ids else -1
            self.selected = ids[(i + 1) % len(ids)]

    async def action_quit(self):
        await self.session.close()
        self.exit()

    async def on_unmount(self):
        await self.session.close()

    # --- commands --------------------------------------------------------------------
    def _target(self):
        if self.selected is None:
            self.show_report_text("no vehicle selected", ok=False)
        return self.selected

    def show_report(self, report):
        """Toast a `Report` (it is already in the messages panel)."""
        self.last_report = report
        self.notify(report.text, severity="information" if report.ok else "error",
                    timeout=4 if report.ok else 8)

    def show_report_text(self, text, ok=True):
        """Note a ground-station line and toast it."""
        self.session.note(text, 6 if ok else 3)
        self.notify(text, severity="information" if ok else "error")

    async def _confirm(self, question, label):
        return bool(await self.push_screen_wait(ConfirmScreen(question, label)))

    def action_arm(self):
        self.arm_flow()

    @work(group="command")
    async def arm_flow(self):
        """Confirm, then arm the selected vehicle."""
        sysid = self._target()
        if sysid is None:
            return
        if not await self._confirm(f"Arm vehicle {sysid}? Motors will start.", "Arm"):
            self.show_report_text("arm cancelled")
            return
        self.show_report(await self.session.arm(sysid))

    def action_arm_all(self):
        self.arm_all_flow()

    @work(group="command")
    async def arm_all_flow(self):
        """Confirm, then arm every vehicle (one line with each ACK counted)."""
        count = len(self.fleet)
        if not await self._confirm(f"Arm ALL {count} vehicles? Motors will start.", "Arm all"):
            self.show_report_text("arm all cancelled")
            return
        self.show_report(await self.session.arm_all())

    def action_mode_all(self):
        self.mode_all_flow()

    @work(group="command")
    async def mode_all_flow(self, name=None):
        """Choose a mode every vehicle knows (or use `name`) and switch them all."""
        if name is None:
            name = await self.push_screen_wait(ModeSelectScreen(self.session.common_mode_names()))
            if name is None:
                return
        self.show_report(await self.session.set_mode_all(name))

    def action_disarm(self):
        self.disarm_flow()

    @work(group="command")
    async def disarm_flow(self):
        """Disarm; in flight only after confirmation (and forced)."""
        sysid = self._target()
        if sysid is None:
            return
        view = self.selected_view()
        flying = view is not None and in_flight(view)
        if flying and not await self._confirm(
                f"Vehicle {sysid} is IN FLIGHT. Disarm anyway? It will fall.", "Disarm"):
            self.show_report_text("disarm cancelled")
            return
        self.show_report(await self.session.disarm(sysid, force=flying))

    def action_mode(self):
        self.mode_flow()

    @work(group="command")
    async def mode_flow(self, name=None):
        """Choose a mode (or use `name`) and switch to it."""
        sysid = self._target()
        view = self.selected_view()
        if sysid is None or view is None:
            return
        if name is None:
            name = await self.push_screen_wait(ModeSelectScreen(view.mode_names, view.mode))
            if name is None:
                return
        self.show_report(await self.session.set_mode(sysid, name))

    def action_takeoff(self):
        self.takeoff_flow()

    @work(group="command")
    async def takeoff_flow(self):
        """Ask for the altitude and take off."""
        sysid = self._target()
        if sysid is None:
            return
        altitude = await self.push_screen_wait(PromptScreen(
            "Take-off altitude, m above home (1-500):",
            lambda text: parse_number(text, "altitude", 1.0, 500.0), "10"))
        if altitude is None:
            return
        self.show_report(await self.session.takeoff(sysid, altitude))

    def action_land(self):
        self.land_flow()

    @work(group="command")
    async def land_flow(self):
        """Confirm, then land here."""
        sysid = self._target()
        if sysid is None:
            return
        if not await self._confirm(f"Land vehicle {sysid} here?", "Land"):
            self.show_report_text("land cancelled")
            return
        self.show_report(await self.session.land(sysid))

    def action_rtl(self):
        self.rtl_flow()

    @work(group="command")
    async def rtl_flow(self):
        """Confirm, then return to launch."""
        sysid = self._target()
        if sysid is None:
            return
        if not await self._confirm(f"Return vehicle {sysid} to launch?", "RTL"):
            self.show_report_text("RTL cancelled")
            return
        self.show_report(await self.session.return_to_launch(sysid))

    def action_mission_start(self):
        self.mission_start_flow()

    @work(group="command")
    async def mission_start_flow(self):
        """Start (or resume) the uploaded mission."""
        sysid = self._target()
        if sysid is not None:
            self.show_report(await self.session.start_mission(sysid))

    def action_mission_pause(self):
        self.mission_pause_flow()

    @work(group="command")
    async def mission_pause_flow(self):
        """Hold position (LOITER)."""
        sysid = self._target()
        if sysid is not None:
            self.show_report(await self.session.pause_mission(sysid))

    def action_go_to(self):
        self.go_to_flow()

    @work(group="command")
    async def go_to_flow(self):
        """Ask for a point and fly there in GUIDED."""
        sysid = self._target()
        view = self.selected_view()
        if sysid is None:
            return
        default = ""
        if view is not None and view.latitude_deg is not None:
            default = (f"{view.latitude_deg:.6f}, {view.longitude_deg:.6f}, "
                       f"{max(view.altitude_relative or 0.0, 10.0):.0f}")
        target = await self.push_screen_wait(PromptScreen(
            "Go to LAT, LON, ALT (deg, deg, m above home):", parse_go_to, default))
        if target is None:
            return
        self.show_report(await self.session.go_to(sysid, *target))

    # --- help, palette, captures -----------------------------------------------------
    def help_entries(self):
        """``(key, description)`` of every binding of the app and the current screen."""
        entries = []
        for binding in list(self.BINDINGS) + list(getattr(self.screen, "BINDINGS", [])):
            if isinstance(binding, tuple):
                binding = Binding(*binding)
            entries.append((binding.key, binding.description or binding.action))
        return entries

    def action_help(self):
        self.push_screen(HelpScreen(self.help_entries()))

    def action_capture(self):
        svg, txt = save_captures(self, "skyloop-screenshot")
        self.show_report_text(f"saved {svg} and {txt}")

    def get_system_commands(self, screen):
        yield from super().get_system_commands(screen)
        commands = [
            ("Arm", "arm the selected vehicle (asks first)", self.action_arm),
            ("Arm all", "arm every vehicle (asks first)", self.action_arm_all),
            ("Mode all...", "switch every vehicle to one mode", self.action_mode_all),
            ("Disarm", "disarm the selected vehicle", self.action_disarm),
            ("Mode...", "choose a flight mode", self.action_mode),
            ("Take off", "take off to an altitude", self.action_takeoff),
            ("Land", "land here (asks first)", self.action_land),
            ("Return to launch", "RTL (asks first)", self.action_rtl),
            ("Mission start", "start or resume the mission", self.action_mission_start),
            ("Mission pause", "hold position in LOITER", self.action_mission_pause),
            ("Go to", "fly to a point (GUIDED)", self.action_go_to),
            ("Next vehicle", "select the next vehicle", self.action_next_vehicle),
            ("Screenshot", "save SVG and text captures", self.action_capture),
        ]
        for name in ("fly", "params", "mission", "tune", "logs"):
            commands.append((f"Show {name}", f"switch to the {name} section",
                             lambda n=name: self.switch_mode(n)))
        view = self.selected_view()
        for mode in (view.mode_names if view is not None else ()):
            commands.append((f"Mode {mode}", f"switch the selected vehicle to {mode}",
                             lambda m=mode: self.mode_flow(m)))
        for title, help_text, callback in commands:
            yield SystemCommand(title, help_text, callback)


def run_app(urls, tlog=None, stream_rate=10.0):
    """Run the app in the terminal until the user quits; returns the exit code."""
    app = GroundStationApp(Session(urls, tlog=tlog, stream_rate=stream_rate))
    app.run()
    return app.return_code or 0
