"""Flight recording: .tlog, video and MCAP that the field's tools open, crash-safe.

The recorder is one more bus subscriber (DESIGN §1) plus a hook where MAVLink bytes cross;
a background thread writes. :class:`Recording` reads a flight back (also a crashed one),
for replay, scoring and ``chasecam logs``. Format: ``docs/recording.md``.
"""

from chasecam.record.reader import Recording, find_recordings
from chasecam.record.recorder import Recorder, RecordOptions, new_folder

__all__ = ["RecordOptions", "Recorder", "Recording", "find_recordings", "new_folder"]
