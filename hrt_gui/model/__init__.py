"""The paper's machine model: parameters, nonlinear and linearised models, inverses."""
