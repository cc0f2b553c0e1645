"""Rerun streaming and sessions: :mod:`~explorer.recording.streamer` (the per-iteration
callback that logs a run), :mod:`~explorer.recording.blueprint` (its layout),
:mod:`~explorer.recording.viewer` (a rerun server for live view and replay),
:mod:`~explorer.recording.sessions` (recording a run as a session, resuming it) and
:mod:`~explorer.recording.store` (finding, listing and checking saved sessions).
"""
