"""Media of episodes: snapshots, Rerun recordings, offscreen rendering, MP4 videos and PNG frames.

Every medium draws :class:`~benchmark.media.snapshot.Snapshot` objects, so recordings
and videos show the same things; :class:`~benchmark.media.observers.EpisodeMedia` is
the episode observer that drives them and never fails an episode.
"""
