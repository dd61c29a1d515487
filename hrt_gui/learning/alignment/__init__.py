"""Putting a record on the drive's grid, on the clock or on the test's events.

* :mod:`.grid`: velocity, clock, rate and length of a record from any source brought onto
  the drive's time grid (Sections 2 and 4.2).
* :mod:`.events`: the run-up shift, the impact instant and the specimen as a function of
  position (Sections 2 and 7: index by displacement, not by elapsed time).
"""
