"""MAVLink links: connection strings, transports, framing, routing and statistics."""

from gcs.link.hub import GCS_COMPONENT_ID, GCS_SYSTEM_ID, Hub, Subscription, SystemRecord
from gcs.link.link import Link
from gcs.link.stats import SenderStatistics, SequenceTracker
from gcs.link.url import LinkSpec, parse_connection_string

__all__ = [
    "Hub", "Subscription", "SystemRecord", "GCS_SYSTEM_ID", "GCS_COMPONENT_ID", "Link",
    "SenderStatistics", "SequenceTracker", "LinkSpec", "parse_connection_string",
]
