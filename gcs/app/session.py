"""The app's one link to the ground-station core: vehicles, commands, transfers, logs.

`Session` wraps an `AsyncGroundStation` for the Textual app. It runs on the app's own
event loop (the core is asyncio), turns every outcome into a `Report` (never an
exception), keeps the message log (command results and STATUSTEXT) and the plot
history, and builds frozen `VehicleView` snapshots for the widgets. The app holds one
session, injected at construction, so tests can give it their own.
"""

import asyncio
import math
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

from gcs.api import connect_async
from gcs.errors import FileFormatError, GcsError, UnknownModeError
from gcs.excitation import ExcitationRefused, abort_excitation, run_excitation
from gcs.files import read_mission_file
from gcs.files.param_file import read_param_file, write_param_file
from gcs.files.plan import Plan, write_plan
from gcs.files.tlog import TlogWriter, iter_tlog_packets
from gcs.files.wpl import write_wpl
from gcs.ident.model_file import read_model
from gcs.formation.geometry import ned_offset  # flat earth; re-exported for the widgets
from gcs.link.codec import mavlink
from gcs.link.url import parse_connection_string
from gcs.logs_command import download_and_save
from gcs.services.param import diff_params
from gcs.tune_command import TuneInputError, commit_upload, plan_upload, read_controller_file

__all__ = ["Session", "Report", "LogEntry", "VehicleView", "History", "Severity",
           "STALE_AFTER", "ned_offset", "in_flight", "system_status_name", "gps_fix_name"]

# a vehicle silent for longer than this is shown stale, s
STALE_AFTER = 1.5
_STATUS_NAMES = {k: e.name[len("MAV_STATE_"):] for k, e in mavlink.enums["MAV_STATE"].items()}
_FIX_NAMES = {0: "NO GPS", 1: "NO FIX", 2: "2D", 3: "3D", 4: "DGPS", 5: "RTK FLOAT",
              6: "RTK FIXED", 7: "STATIC", 8: "PPP"}


class Severity:
    """MAV_SEVERITY values used for the messages panel."""

    EMERGENCY = 0
    ALERT = 1
    CRITICAL = 2
    ERROR = 3
    WARNING = 4
    NOTICE = 5
    INFO = 6
    DEBUG = 7


def system_status_name(status):
    """MAV_STATE name without its prefix (``STANDBY``, ``ACTIVE``...)."""
    return _STATUS_NAMES.get(status, str(status))


def gps_fix_name(fix_type):
    """GPS_FIX_TYPE as a short name, ``-`` if unknown."""
    return "-" if fix_type is None else _FIX_NAMES.get(fix_type, str(fix_type))


@dataclass(frozen=True)
class Report:
    """The outcome of one operation, as the user reads it.

    Attributes
    ----------
    ok : bool
    text : str
    value : object
        The operation's result (items, parameters ...), if any.
    """

    ok: bool
    text: str
    value: object = None


@dataclass(frozen=True)
class LogEntry:
    """One line of the messages panel.

    Attributes
    ----------
    time : float
        Wall-clock time, s since the epoch.
    severity : int
        MAV_SEVERITY.
    source : str
        ``sys N`` for a vehicle's STATUSTEXT, ``gcs`` for the ground station.
    text : str
    """

    time: float
    severity: int
    source: str
    text: str


@dataclass(frozen=True)
class VehicleView:
    """What the widgets show of one vehicle at one instant (SI units, degrees for angles).

    Unknown values are None.
    """

    system_id: int
    mav_type: int
    is_copter: bool
    mode: str
    mode_names: tuple
    armed: bool
    system_status: str
    latitude_deg: float
    longitude_deg: float
    altitude_msl: float
    altitude_relative: float
    north: float
    east: float
    down: float
    roll_deg: float
    pitch_deg: float
    yaw_deg: float
    airspeed: float
    groundspeed: float
    climb_rate: float
    heading_deg: float
    throttle: float
    battery_voltage: float
    battery_current: float
    battery_remaining: float
    gps_fix: str
    gps_satellites: int
    home: tuple
    mission_current: int
    mission_total: int
    last_reached: int
    wp_distance: float
    alt_error: float
    xtrack_error: float
    servo_pwm: tuple
    landed_state: int
    loss_percent: float
    rate: float
    age: float
    stale: bool


def in_flight(view):
    """True unless the vehicle reports being on the ground (or is disarmed)."""
    if not view.armed:
        return False
    if view.landed_state in (mavlink.MAV_LANDED_STATE_ON_GROUND,):
        return False
    if view.landed_state == mavlink.MAV_LANDED_STATE_UNDEFINED:
        return (view.altitude_relative or 0.0) > 1.0
    return True


class History:
    """Recent samples of one vehicle for the plots and the map track.

    Parameters
    ----------
    seconds : float
        How much history to keep.
    rate : float
        Samples per second (the session's tick rate).
    """

    SERIES = ("altitude", "altitude_target", "roll", "pitch", "yaw", "xtrack_error",
              "alt_error", "servo1", "servo2", "servo3", "servo4")

    def __init__(self, seconds=300.0, rate=10.0):
        n = max(10, int(seconds * rate))
        self.time = deque(maxlen=n)
        self.series = {name: deque(maxlen=n) for name in self.SERIES}
        self.track = deque(maxlen=2000)

    def add(self, t, view):
        """Append one sample from a `VehicleView`."""
        nan = math.nan
        alt = view.altitude_relative
        values = {
            "altitude": alt, "altitude_target": (alt + view.alt_error) if alt is not None
            and view.alt_error is not None else None,
            "roll": view.roll_deg, "pitch": view.pitch_deg, "yaw": view.yaw_deg,
            "xtrack_error": view.xtrack_error, "alt_error": view.alt_error,
        }
        for k in range(4):
            values[f"servo{k + 1}"] = view.servo_pwm[k] if len(view.servo_pwm) > k else None
        self.time.append(t)
        for name, series in self.series.items():
            v = values.get(name)
            series.append(nan if v is None else float(v))
        if view.north is not None:
            last = self.track[-1] if self.track else None
            if last is None or math.hypot(view.north - last[0], view.east - last[1]) > 0.5:
                self.track.append((view.north, view.east))

    def window(self, names, seconds):
        """``(times relative to now, {name: values})`` for the last `seconds`."""
        if not self.time:
            return [], {name: [] for name in names}
        now = self.time[-1]
        start = 0
        times = list(self.time)
        while start < len(times) and times[start] < now - seconds:
            start += 1
        return ([t - now for t in times[start:]],
                {name: list(self.series[name])[start:] for name in names})


@dataclass
class _Extras:
    """Messages the core's telemetry does not keep: NAV_CONTROLLER_OUTPUT, SERVO_OUTPUT_RAW."""

    wp_distance: float = None
    alt_error: float = None
    xtrack_error: float = None
    servo_pwm: tuple = ()
    cancel: object = None
    status_seen: object = None
    history: History = field(default_factory=History)


class Session:
    """The ground station as the app uses it.

    Parameters
    ----------
    urls : list of str
        Connection strings to open.
    tlog : str or Path, optional
        Record a .tlog from the start (file or directory).
    stream_rate : float
        Telemetry rate to request from each vehicle, Hz.
    tick : float
        Period of the snapshots sent to the widgets, s.
    connect : callable
        ``await connect(urls, tlog=..., stream_rate=...)`` → `AsyncGroundStation`
        (injectable for tests).
    """

    def __init__(self, urls=(), *, tlog=None, stream_rate=10.0, tick=0.1,
                 connect=connect_async):
        self.urls = [urls] if isinstance(urls, str) else list(urls)
        self.tlog = tlog
        self.stream_rate = stream_rate
        self.tick = tick
        self._connect = connect
        self.gs = None
        self.log = []
        self._extras = {}
        self.mission_items = []
        self.mission_path = None
        self.replays = []

    # --- lifecycle -------------------------------------------------------------------
    async def open(self):
        """Open the links; a `Report` says whether it worked."""
        try:
            for url in self.urls:
                parse_connection_string(url)
            self.gs = await self._connect(self.urls, tlog=self.tlog,
                                          stream_rate=self.stream_rate)
        except (GcsError, OSError) as exc:
            return self._report(False, f"cannot connect: {exc}")
        where = ", ".join(self.urls) or "no link"
        return self._report(True, f"listening on {where}", severity=Severity.INFO)

    async def close(self):
        """Close links and log (idempotent)."""
        if self.gs is not None:
            for extras in self._extras.values():
                if extras.cancel is not None:
                    extras.cancel.cancel()
            gs, self.gs = self.gs, None
            try:
                await gs.close()
            except GcsError:
                pass

    @property
    def connected(self):
        """True once the links are open."""
        return self.gs is not None

    # --- vehicles and snapshots ------------------------------------------------------
    def system_ids(self):
        """System ids heard so far, sorted."""
        return sorted(self.gs.vehicles) if self.gs is not None else []

    def vehicle(self, system_id):
        """The core's `Vehicle`, or None."""
        if self.gs is None:
            return None
        return self.gs.vehicles.get(system_id)

    def history(self, system_id):
        """The `History` of a vehicle (empty if never heard)."""
        extras = self._extras.get(system_id)
        return extras.history if extras is not None else History()

    def snapshot(self):
        """Views of every vehicle, updating history and the message log; tuple by id."""
        views = []
        now = time.monotonic()
        for sysid in self.system_ids():
            v = self.gs.vehicles[sysid]
            extras = self._extras_of(v)
            view = self._view(v, extras)
            extras.history.add(now, view)
            self._collect_status(v, extras)
            views.append(view)
        return tuple(views)

    def _extras_of(self, vehicle):
        extras = self._extras.get(vehicle.system_id)
        if extras is None:
            extras = self._extras[vehicle.system_id] = _Extras()

            def on_message(msg, extras=extras):
                kind = msg.get_type()
                if kind == "NAV_CONTROLLER_OUTPUT":
                    extras.wp_distance = float(msg.wp_dist)
                    extras.alt_error = msg.alt_error
                    extras.xtrack_error = msg.xtrack_error
                elif kind == "SERVO_OUTPUT_RAW":
                    extras.servo_pwm = tuple(getattr(msg, f"servo{k}_raw") for k in range(1, 9))

            extras.cancel = vehicle.channel.subscribe(on_message)
        return extras

    @staticmethod
    def _view(v, extras):
        s = v.state
        link = v.link_status()
        home = None
        north = east = down = None
        if s.has_home:
            home = (s.home_latitude_deg, s.home_longitude_deg, s.home_altitude_msl)
            if s.latitude_deg is not None:
                north, east = ned_offset(s.latitude_deg, s.longitude_deg, home[0], home[1])
                down = -(s.altitude_msl - home[2])

        def deg(x):
            return None if x is None else math.degrees(x)

        return VehicleView(
            system_id=v.system_id, mav_type=s.mav_type, is_copter=v.is_copter, mode=s.mode,
            mode_names=tuple(v.mode_names), armed=s.armed,
            system_status=system_status_name(s.system_status),
            latitude_deg=s.latitude_deg, longitude_deg=s.longitude_deg,
            altitude_msl=s.altitude_msl, altitude_relative=s.altitude_relative,
            north=north, east=east, down=down, roll_deg=deg(s.roll), pitch_deg=deg(s.pitch),
            yaw_deg=deg(s.yaw), airspeed=s.airspeed, groundspeed=s.groundspeed,
            climb_rate=s.climb_rate, heading_deg=deg(s.heading), throttle=s.throttle,
            battery_voltage=s.battery_voltage, battery_current=s.battery_current,
            battery_remaining=s.battery_remaining, gps_fix=gps_fix_name(s.gps_fix_type),
            gps_satellites=s.gps_satellites, home=home, mission_current=s.mission_current,
            mission_total=s.mission_total, last_reached=s.last_reached,
            wp_distance=extras.wp_distance, alt_error=extras.alt_error,
            xtrack_error=extras.xtrack_error, servo_pwm=extras.servo_pwm,
            landed_state=s.landed_state,
            loss_percent=100.0 * link.loss_fraction, rate=link.rate, age=link.age,
            stale=link.age > STALE_AFTER)

    def _collect_status(self, vehicle, extras):
        # status_texts is a bounded deque: find the last entry already logged by identity
        new = []
        for entry in reversed(vehicle.state.status_texts):
            if entry is extras.status_seen:
                break
            new.append(entry)
        if new:
            extras.status_seen = new[0]
            wall = time.time()
            for entry in reversed(new):
                self.log.append(LogEntry(wall, entry.severity, f"sys {vehicle.system_id}",
                                         entry.text))

    # --- messages --------------------------------------------------------------------
    def note(self, text, severity=Severity.INFO):
        """Add a ground-station line to the message log."""
        self.log.append(LogEntry(time.time(), severity, "gcs", text))

    def _report(self, ok, text, value=None, severity=None):
        if severity is None:
            severity = Severity.NOTICE if ok else Severity.ERROR
        self.note(text, severity)
        return Report(ok, text, value)

    async def _run(self, system_id, label, coro_factory, done_text=None):
        v = self.vehicle(system_id)
        if v is None:
            return self._report(False, f"{label}: no vehicle selected")
        try:
            value = await coro_factory(v)
        except UnknownModeError as exc:
            return self._report(False, f"{label}: {exc}")
        except GcsError as exc:
            return self._report(False, f"{label} refused: {exc}")
        except (OSError, ValueError) as exc:
            return self._report(False, f"{label} failed: {exc}")
        except asyncio.CancelledError:
            raise
        except Exception as exc:  # a bug: still one line, never a traceback
            return self._report(False, f"{label}: internal error ({type(exc).__name__}): {exc}")
        if callable(done_text):
            done_text = done_text(value)
        return self._report(True, done_text or f"{label}: accepted (MAV_RESULT_ACCEPTED)", value)

    # --- commands --------------------------------------------------------------------
    async def arm(self, system_id):
        """Arm and wait for the heartbeat to show it."""
        return await self._run(system_id, "arm", lambda v: v.arm())

    async def disarm(self, system_id, force=False):
        """Disarm (`force` even in flight)."""
        return await self._run(system_id, "disarm", lambda v: v.disarm(force=force))

    async def set_mode(self, system_id, name):
        """Switch mode by name."""
        return await self._run(system_id, f"mode {name.strip().upper()}",
                               lambda v: v.set_mode(name))

    async def takeoff(self, system_id, altitude):
        """Take off to `altitude` m above home (copters: GUIDED + NAV_TAKEOFF)."""
        return await self._run(system_id, f"takeoff {altitude:g} m",
                               lambda v: v.takeoff(altitude))

    async def land(self, system_id):
        """Land here."""
        return await self._run(system_id, "land", lambda v: v.land())

    async def return_to_launch(self, system_id):
        """Return to launch."""
        return await self._run(system_id, "RTL", lambda v: v.return_to_launch())

    async def start_mission(self, system_id):
        """MISSION_START; a vehicle that stays out of AUTO is switched to AUTO."""
        async def start(v):
            await v.start_mission()
            if v.state.mode != "AUTO":
                try:
                    await v.wait_for(lambda s: s.mode == "AUTO", 2.0, "mode AUTO")
                except GcsError:
                    await v.set_mode("AUTO")
        return await self._run(system_id, "mission start", start)

    async def pause_mission(self, system_id):
        """Pause: hold position in LOITER (resume with mission start or AUTO)."""
        return await self._run(system_id, "mission pause", lambda v: v.set_mode("LOITER"))

    # --- every vehicle at once (gcs.group: one result per system id) ---------------------
    def common_mode_names(self):
        """Mode names every vehicle heard knows (copters and planes differ)."""
        names = None
        for sysid in self.system_ids():
            mine = set(self.gs.vehicles[sysid].mode_names)
            names = mine if names is None else names & mine
        return sorted(names or ())

    async def _run_group(self, label, operation):
        if self.gs is None or not self.gs.vehicles:
            return self._report(False, f"{label}: no vehicles")
        try:
            result = await operation(self.gs.group())
        except GcsError as exc:
            return self._report(False, f"{label} refused: {exc}")
        return self._report(result.ok, result.summary(label), result)

    async def arm_all(self):
        """Arm every vehicle; the report counts the ACKs and names who refused."""
        return await self._run_group("arm all", lambda group: group.arm())

    async def set_mode_all(self, name):
        """Switch every vehicle to mode `name`."""
        return await self._run_group(f"mode {name.strip().upper()} all",
                                     lambda group: group.set_mode(name))

    async def go_to(self, system_id, latitude_deg, longitude_deg, altitude):
        """Fly to a point in GUIDED (DO_REPOSITION), altitude above home."""
        return await self._run(
            system_id, f"go to {latitude_deg:.6f}, {longitude_deg:.6f}, {altitude:g} m",
            lambda v: v.reposition(latitude_deg, longitude_deg, altitude))

    # --- mission ---------------------------------------------------------------------
    def load_mission(self, path):
        """Read a .plan or QGC WPL file into `mission_items` (home as item 0)."""
        try:
            items = read_mission_file(path)
        except FileFormatError as exc:
            return self._report(False, f"cannot load mission: {exc}")
        except OSError as exc:
            return self._report(False, f"cannot load mission: {exc.strerror or exc}: {path}")
        self.mission_items = items
        self.mission_path = str(path)
        return self._report(True, f"loaded {len(items)} items from {path}", items,
                            Severity.INFO)

    def save_mission(self, path, mav_type=mavlink.MAV_TYPE_HELICOPTER):
        """Write `mission_items` as .plan (by extension) or QGC WPL 110."""
        try:
            if str(path).lower().endswith(".plan"):
                write_plan(path, Plan.from_mission_items(self.mission_items, vehicle_type=mav_type))
            else:
                write_wpl(path, self.mission_items)
        except OSError as exc:
            return self._report(False, f"cannot save mission: {exc.strerror or exc}: {path}")
        return self._report(True, f"saved {len(self.mission_items)} items to {path}",
                            severity=Severity.INFO)

    async def upload_mission(self, system_id, progress=None):
        """Upload `mission_items`; ``progress(done, total)``."""
        items = list(self.mission_items)
        if not items:
            return self._report(False, "upload: no mission loaded")
        return await self._run(system_id, "mission upload",
                               lambda v: v.mission.upload(items, progress=progress),
                               f"uploaded {len(items)} items (MAV_MISSION_ACCEPTED)")

    async def download_mission(self, system_id, progress=None):
        """Download the vehicle's mission into `mission_items`."""
        report = await self._run(system_id, "mission download",
                                 lambda v: v.mission.download(progress=progress))
        if report.ok:
            self.mission_items = list(report.value)
            self.note(f"downloaded {len(report.value)} items")
        return report

    # --- parameters ------------------------------------------------------------------
    def params(self, system_id):
        """Cached ``name → Param`` of a vehicle."""
        v = self.vehicle(system_id)
        return dict(v.params.cache) if v is not None else {}

    def has_params(self, system_id, prefix):
        """True if the vehicle's cached parameters include a name starting with `prefix`."""
        return any(name.startswith(prefix) for name in self.params(system_id))

    async def download_params(self, system_id, progress=None):
        """Download every parameter."""
        return await self._run(system_id, "parameter download",
                               lambda v: v.params.download(progress=progress),
                               "parameters downloaded")

    async def set_param(self, system_id, name, value):
        """Set one parameter (the vehicle's echo confirms it)."""
        return await self._run(system_id, f"set {name}", lambda v: v.params.set(name, value),
                               f"{name} = {value} (confirmed by the vehicle)")

    async def set_params(self, system_id, values, progress=None):
        """Set several parameters, stopping at the first failure."""
        return await self._run(system_id, f"set {len(values)} parameters",
                               lambda v: v.params.set_many(values, progress=progress),
                               f"set {len(values)} parameters (confirmed by the vehicle)")

    async def excitation_available(self, system_id):
        """True if the vehicle has the SID_* parameters of the excitation service."""
        if self.has_params(system_id, "SID_"):
            return True
        v = self.vehicle(system_id)
        if v is None:
            return False
        # ask even when some parameters are cached: the vehicle broadcasts the ones its
        # own code changes (COMPASS_DEC at the first fix), so a cache is no full list
        try:
            await v.params.read("SID_AXIS", timeout=0.5, retries=1)
        except GcsError:
            return False
        return True

    async def run_excitation(self, system_id, spec, progress=None):
        """Fly an `ExcitationSpec` (gcs.excitation); ok only when it ran to its end.

        ``progress(elapsed_s, record_s)`` follows the vehicle's clock.
        """
        async def fly(v):
            try:
                return await run_excitation(v, spec, progress=progress, note=self.note)
            except ExcitationRefused as exc:
                raise GcsError(exc.reason) from None  # _run words it "excitation refused: ..."

        report = await self._run(system_id, "excitation", fly,
                                 lambda outcome: f"excitation {outcome.result}")
        if report.ok and not report.value.finished:
            return Report(False, report.text, report.value)
        return report

    async def abort_excitation(self, system_id):
        """Stop the vehicle's excitation (aux 184 low: it fades the input out)."""
        return await self._run(system_id, "excitation abort", abort_excitation,
                               "excitation abort accepted (the vehicle fades the input out)")

    async def download_log(self, system_id, out=None, progress=None):
        """Download the latest on-board log and save it as ``gcs logs download`` does."""
        def saved(value):
            path, download = value
            check = {True: ", CRC-32 verified", None: "", False: ", CRC-32 MISMATCH"}[download.verified]
            return f"log {download.log_id}: {download.size} bytes saved to {path}{check}"
        return await self._run(system_id, "log download",
                               lambda v: download_and_save(v, None, out, progress=progress), saved)

    def read_param_file(self, path):
        """Read a .param file; the `Report` value is the name → value dict."""
        try:
            values = read_param_file(path)
        except FileFormatError as exc:
            return self._report(False, f"cannot read parameters: {exc}")
        except OSError as exc:
            return self._report(False, f"cannot read parameters: {exc.strerror or exc}: {path}")
        return Report(True, f"read {len(values)} parameters from {path}", values)

    def read_controller_file(self, path):
        """Read and check a state-space controller file (``gcs synth``'s export, as
        ``gcs tune upload`` does); the `Report` value is the `ControllerFile`."""
        try:
            cf = read_controller_file(path)
        except TuneInputError as exc:
            return self._report(False, f"cannot use the controller: {exc}")
        return Report(True, f"{cf.prefix[:-1]} controller of order {cf.order}, CRC {cf.crc}", cf)

    async def plan_controller(self, system_id, controller, progress=None):
        """Download the vehicle's parameters and diff a `ControllerFile` against them
        (`gcs.tune_command.plan_upload`); the `Report` value is the `UploadPlan`."""
        return await self._run(system_id, "controller diff",
                               lambda v: plan_upload(v, controller, progress=progress),
                               lambda plan: f"{len(plan.changes)} of {plan.compared} controller "
                                            f"values differ on vehicle {system_id}")

    async def commit_controller(self, system_id, plan, progress=None):
        """Stage `plan`'s values, commit the CRC and read ``<P>ACTIVE`` back, as
        ``gcs tune upload`` does (`gcs.tune_command.commit_upload`); not ok when the vehicle
        refuses (its STATUSTEXT is in the text). The value is ``(reported, texts)``."""
        cf = plan.file

        def done(value):
            reported, texts = value
            return (f"committed: {cf.active_name} = {reported}"
                    + (f" ({texts[-1]})" if texts else ""))
        return await self._run(system_id, "controller upload",
                               lambda v: commit_upload(v, plan, progress=progress), done)

    def read_model_file(self, path):
        """Read an identified-model file (``gcs ident --out``); the value is the `ModelFile`."""
        try:
            model = read_model(path)
        except FileFormatError as exc:
            return self._report(False, f"cannot read the model: {exc}")
        return Report(True, f"read the model {path}", model)

    def save_params(self, system_id, path):
        """Write the vehicle's cached parameters to a .param file."""
        values = {name: p.value for name, p in self.params(system_id).items()}
        if not values:
            return self._report(False, "save: no parameters downloaded yet")
        try:
            write_param_file(path, values)
        except OSError as exc:
            return self._report(False, f"cannot save parameters: {exc.strerror or exc}: {path}")
        return self._report(True, f"saved {len(values)} parameters to {path}",
                            severity=Severity.INFO)

    def diff_params(self, system_id, wanted):
        """Differences between a file's values and the vehicle's (only names in the file)."""
        current = {name: p.value for name, p in self.params(system_id).items()}
        return diff_params(wanted, {k: current[k] for k in wanted if k in current})

    # --- logging ---------------------------------------------------------------------
    @property
    def recording(self):
        """Path of the .tlog being written, or None."""
        if self.gs is None or self.gs.hub.tlog is None:
            return None
        return self.gs.hub.tlog.path

    def recording_size(self):
        """Bytes written so far to the current .tlog (0 if none)."""
        path = self.recording
        try:
            return Path(path).stat().st_size if path is not None else 0
        except OSError:
            return 0

    def start_recording(self, path):
        """Start writing every packet to a .tlog (file or directory)."""
        if self.gs is None:
            return self._report(False, "record: not connected")
        if self.gs.hub.tlog is not None:
            return self._report(False, f"already recording to {self.gs.hub.tlog.path}")
        try:
            writer = TlogWriter(path)
        except OSError as exc:
            return self._report(False, f"cannot record: {exc.strerror or exc}: {path}")
        self.gs.hub.tlog = writer
        return self._report(True, f"recording to {writer.path}", severity=Severity.INFO)

    def stop_recording(self):
        """Close the .tlog being written."""
        if self.gs is None or self.gs.hub.tlog is None:
            return self._report(False, "not recording")
        writer = self.gs.hub.tlog
        self.gs.hub.tlog = None
        try:
            writer.close()
        except OSError as exc:
            return self._report(False, f"closing {writer.path}: {exc}")
        return self._report(True, f"recording stopped: {writer.path}", severity=Severity.INFO)

    async def replay(self, path, speed=1.0):
        """Replay a .tlog as one more link (its vehicles appear in the list)."""
        if self.gs is None:
            return self._report(False, "replay: not connected")
        try:
            first = next(iter_tlog_packets(path), None)
        except FileFormatError as exc:
            return self._report(False, f"cannot replay: {exc}")
        except OSError as exc:
            return self._report(False, f"cannot replay: {exc.strerror or exc}: {path}")
        if first is None:
            return self._report(False, f"cannot replay: {path} holds no MAVLink records")
        try:
            await self.gs.add_link(f"tlog:{path}@{speed:g}")
        except GcsError as exc:
            return self._report(False, f"cannot replay: {exc}")
        self.replays.append(str(path))
        return self._report(True, f"replaying {path} at {speed:g}x", severity=Severity.INFO)
