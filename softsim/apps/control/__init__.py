"""Control with the learned model: ``softsim control``.

Plans cable-pull sequences with a learned step model (sampling MPC, :mod:`learning.planning`)
and runs them closed loop on the simulated robot (:mod:`.plant`), against an oracle that plans
with the simulator itself; :mod:`.run` drives a whole run and writes its files, :mod:`.models`
turns the DL model and the baselines into step models, :mod:`.report` the table and
:mod:`.figures` the path figure.
"""
