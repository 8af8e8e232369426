"""Why this plan, in-process: the chosen trajectory coloured by its planned speed, its speed
profile in the speed plot, and every candidate's status, cost, iterations and solve time."""

import numpy as np

from app import style
from tests.app.test_timeline import steps


def test_the_chosen_plan_is_explained(app):
    steps(app, 2)
    app.draw()
    view = app.runner.view()
    plan = view.frame.plan
    traj = plan.trajectory
    colours = app.scene.candidates["chosen"].colors
    assert colours.shape == (len(traj.x) - 1, 2, 3)
    mid = (traj.U[0] + traj.U[1]) / 2
    assert tuple(colours[0, 0]) == style.speed_colours([mid])[0]
    t, u, _ghost, planned = app.panel.plot_speed.data
    ahead = t > view.t + 1e-9
    assert ahead.any() and np.isnan(u[ahead]).all()  # the plan goes beyond the present
    assert np.isfinite(planned[ahead]).any()
    table = app.panel.candidates.content
    assert table.count("\n| ") == len(plan.candidates) + 1  # the header and a row each
    if plan.chosen is not None:
        assert "| **chosen** |" in table
        assert f"{plan.best.iterations} |" in table


def test_every_plot_has_labelled_axes(app):
    for plot in (app.panel.plot_speed, app.panel.plot_steer, app.panel.plot_loads):
        x, y = plot.axes
        assert x["label"] == "t [s]" and "[" in y["label"]
