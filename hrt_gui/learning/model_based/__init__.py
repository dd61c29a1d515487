"""The model-based method (beyond the paper, ``docs/beyond-the-paper.md``).

* :mod:`.options`: its tuning (validated without importing the solver).
* :mod:`.full_grid`: the last test on the drive's whole grid, and the finishing of a drive.
* :mod:`.coupled_linear`, :mod:`.coupled_nonlinear`: the identified plant (Figure 3, or
  eq. 1–4 and 29–31) coupled with the specimen measured as a function of position.
* :mod:`.adaptation`: re-fitting the forecast model to the last test.
* :mod:`.problem`: the forecast of the next test and the norm-optimal objective.
* :mod:`.solver`: Gauss–Newton on that objective.
* :mod:`.robust`: the regularisation chosen by its worst forecast over plausible plants.
* :mod:`.iteration`: one model-based iteration end to end.
* :mod:`.agreement`, :mod:`.plant_choice`: what a series of shots says about the model
  (λ_Q from the ratio test; the forecast plant from which one foresaw a shot).
* :mod:`.forecast`: the check before the shot (``|1 − L·G|``, forecast, warnings).
* :mod:`.warm_start`: the first drive for a new specimen from a converged test.
"""
