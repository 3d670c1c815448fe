"""The one place that uses rerun's private API (pinned: rerun-sdk 0.41, see pyproject.toml).

``RecordingStream.save(path, default_blueprint=...)`` stamps the blueprint's rows with the wall
clock: rerun makes that stream inside and offers no switch, so two runs of the same inputs would
give recordings that differ. ``save_with_blueprint`` makes the blueprint stream as rerun 0.41's
``create_in_memory_blueprint`` does, with log_time off. When rerun moves these calls, it falls back
to the public call and warns; upgrading rerun means checking this module first.
"""

from __future__ import annotations

import warnings
from pathlib import Path


def save_with_blueprint(rec, path: Path, application_id: str, blueprint) -> None:
    """Stream ``rec`` to ``path`` with ``blueprint`` as its default blueprint, free of wall-clock times."""
    import rerun as rr

    try:
        import rerun_bindings as bindings

        stream = rr.RecordingStream._from_native(bindings.new_blueprint(
            application_id=application_id, make_default=False, make_thread_default=False,
            default_enabled=True))
        stream.set_log_time_enabled(False)
        stream.set_time("blueprint", sequence=0)
        blueprint._log_to_stream(stream)
        storage = stream.memory_recording().storage
    except (AttributeError, TypeError) as e:   # pragma: no cover - another rerun version
        warnings.warn(f"rerun's blueprint internals changed ({e}); the recording's blueprint will "
                      "carry wall-clock log_time", RuntimeWarning, stacklevel=3)
        rec.save(path, default_blueprint=blueprint)
        return
    bindings.save(path=str(path), default_blueprint=storage, recording=rec.to_native(), write_footer=True)
