"""The on-board DataFlash log: writer (:mod:`.dataflash`), messages, store and logger.

Plain :mod:`struct` packing in ArduPilot's ``.bin`` format; the MAVLink log protocol
that serves these files is :mod:`autopilot.mavlink.log_server`.
"""

from autopilot.onboard_log.dataflash import DataFlashWriter, LogFormat
from autopilot.onboard_log.logger import OnboardLogger
from autopilot.onboard_log.messages import MESSAGES
from autopilot.onboard_log.store import LogInfo, LogStore

__all__ = ["DataFlashWriter", "LogFormat", "MESSAGES", "OnboardLogger", "LogInfo", "LogStore"]
