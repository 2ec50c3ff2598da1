"""Scoring in one room: per-episode metrics (:mod:`.metrics`), running a player on a track's
houses (:mod:`.evaluate`, with :func:`.evaluate.episode_means`, protocol 1's means over episodes),
each house's ceiling (:mod:`.ceilings`), the scores against it (:mod:`.against_ceilings`, with
:func:`.against_ceilings.geometry_intervals`, protocol 2's means and IQMs with intervals over
geometries) and the interval estimators (:mod:`.intervals`)."""
