"""The recording's layout in the viewer: the arm (with the run's text under it) beside the joint series,
with view and container ids derived from their place, so that the same inputs give the same blueprint."""

from __future__ import annotations

import uuid

TIMELINE = "time"
QUANTITIES = ("position", "velocity", "acceleration", "jerk")
UNITS = {"position": "deg", "velocity": "deg/s", "acceleration": "deg/s²", "jerk": "deg/s³"}
LEGEND_MARGIN = 0.3     # the time series' x axes run on by this fraction of the duration, for the legend
NAMESPACE = uuid.UUID("5d0c7f0e-2c1a-4c55-9a3e-6a1f3b7e2017")   # fixed: ids are uuid5 of content


def blueprint(trajectory, joints: int, has_arm: bool, bounds, spatial: bool = False, torque: bool = False):
    """The arm (with the run's text under it) beside the four time series; ids from names."""
    import rerun.blueprint as rrb

    # rerun puts a plot's legend over its first seconds; the x axis runs on past the end instead,
    # and the legend sits in that empty margin, so it covers no sample
    margin = rrb.TimeAxis(view_range=rrb.TimeRange(
        start=rrb.TimeRangeBoundary.absolute(seconds=0.0),
        end=rrb.TimeRangeBoundary.absolute(seconds=trajectory.duration * (1.0 + LEGEND_MARGIN))))
    series = [rrb.TimeSeriesView(origin=f"/{q}", name=f"{q} [{UNITS[q]}]", axis_x=margin,
                                 plot_legend=rrb.PlotLegend(corner=rrb.Corner2D.RightTop))
              for q in QUANTITIES]
    if torque:
        series.append(rrb.TimeSeriesView(origin="/torque", name="torque [N m]", axis_x=margin,
                                         plot_legend=rrb.PlotLegend(corner=rrb.Corner2D.RightTop)))
    text = rrb.Tabs(rrb.TextDocumentView(origin="/run", name="run"),
                    rrb.TextLogView(origin="/knots", name="knots"))
    if has_arm and spatial:
        arm_view = rrb.Spatial3DView(
            origin="/", contents=["+ /arm/**"], name="arm (mm)",
            overrides={"/arm/trace": rrb.VisibleTimeRanges(
                timeline=TIMELINE, start=rrb.TimeRangeBoundary.infinite(),
                end=rrb.TimeRangeBoundary.cursor_relative())})
        left = rrb.Vertical(arm_view, text, row_shares=[3, 1])
    elif has_arm:
        (x0, x1), (y0, y1) = bounds
        arm_view = rrb.Spatial2DView(
            origin="/", contents=["+ /arm/**"], name="arm (mm)",
            visual_bounds=rrb.VisualBounds2D(x_range=[x0, x1], y_range=[y0, y1]),
            overrides={"/arm/trace": rrb.VisibleTimeRanges(
                timeline=TIMELINE, start=rrb.TimeRangeBoundary.infinite(),
                end=rrb.TimeRangeBoundary.cursor_relative())})
        left = rrb.Vertical(arm_view, text, row_shares=[3, 1])
    else:
        left = text
    root = rrb.Horizontal(left, rrb.Vertical(*series), column_shares=[1, 1])
    fix_ids(root, "root")
    return rrb.Blueprint(root, rrb.TimePanel(timeline=TIMELINE), collapse_panels=False)


def fix_ids(part, key: str) -> None:
    """Replace rerun's random view and container uuids by ones derived from the layout position."""
    import rerun.blueprint as rrb

    part.id = uuid.uuid5(NAMESPACE, key)
    if isinstance(part, rrb.Container):
        for i, child in enumerate(part.contents):
            fix_ids(child, f"{key}/{i}")
