"""The paper's learning methods (Sections 4.2 and 5.2) and the first run's drive.

* :mod:`.initial`: the constant (or profiled) first drive from the calibration table.
* :mod:`.linear`: the linear method of Figure 4 (eq. 18–28), and the inputs every
  method shares (the record on the drive's grid, the profiling window, the blend that
  leaves the drive bit for bit unchanged outside it).
* :mod:`.nonlinear`: the nonlinear inverse (eq. 29–34) and its velocity-perturbed variant.
"""
