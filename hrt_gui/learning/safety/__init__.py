"""Drive safety: what every drive passes before it is written or played.

* :mod:`~hrt_gui.learning.safety.checks`: the limits (:class:`DriveLimits`) and the
  checks of a drive against them and against the drive it improves (:func:`check_drive`,
  :func:`clip_drive`).
* :mod:`~hrt_gui.learning.safety.projection`: the projection of a drive onto the drives
  the checks accept; the methods use it as the constraint of their update, so they
  produce safe drives by construction (an addition to the paper).
* :mod:`~hrt_gui.learning.safety.gate`: the writing gate, the one way a drive reaches
  the disk: it encodes, decodes and checks the very bytes that will be written.
"""
