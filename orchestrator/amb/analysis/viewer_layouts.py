"""Viewer layouts of the standard views of a rotor run, for Foxglove and for PlotJuggler.

One description of each view (its panels, their signals) is written in both viewers' formats, so
that the two show the same thing:

* ``hammer``: Lantto (1999) Fig 31, the hammer test: displacements at both bearings, control
  currents and coil voltages of the bearing-1 x axis (upper and lower magnet), the orbits of both
  bearings (y against x) and the run's events;
* ``runup``: Lantto (1999) Fig 44, a run-up with the unbalance compensator: displacements, the
  measured speed, and the synchronous components of the compensated displacements (real and
  imaginary part) against the speed.

Signals are named as the recording and the live view publish them: topic ``/<instance>``, the
ROS 2 field name of each output (``V_up_1x`` -> ``v_up_1x``). Foxglove: a layout file in the app's
export format (``configById`` + ``layout``), for *Layout > Import from file*; PlotJuggler: a layout
XML for *File > Load layout* (the MCAP loaded with its ROS 2 parser, or its Foxglove WebSocket
client connected to ``--live``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree as ET

COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf"]


@dataclass(frozen=True)
class View:
    """One panel: a time plot of ``series`` (topic, field), or an x-y plot of pairs
    ((topic, x field), (topic, y field)) when ``xy``; or the event log when ``log``."""

    title: str
    series: tuple = ()
    xy: bool = False
    log: bool = False


def _xy(topic: str, x: str, y: str) -> tuple:
    return ((topic, x), (topic, y))


#: the views of each layout, in reading order (two columns)
LAYOUTS: dict[str, list[View]] = {
    "hammer": [
        View("displacements [m]", tuple(("/rotor", f"y_{c}") for c in ("1x", "2x", "1y", "2y"))),
        View("currents, bearing 1 x [A]", (("/actuator", "i_up_1x"), ("/actuator", "i_dn_1x"))),
        View("coil voltages, bearing 1 x [V]", (("/actuator", "v_up_1x"), ("/actuator", "v_dn_1x"))),
        View("orbits, y against x [m]", (_xy("/rotor", "y_1x", "y_1y"), _xy("/rotor", "y_2x", "y_2y")), xy=True),
        View("control currents [A]", tuple(("/controller", f"i_ref_{c}") for c in ("1x", "2x", "1y", "2y"))),
        View("events", log=True),
    ],
    "runup": [
        View("displacements [m]", tuple(("/rotor", f"y_{c}") for c in ("1x", "2x", "1y", "2y"))),
        View("measured speed [Hz]", (("/compensator", "speed"),)),
        View(
            "synchronous components against speed [m]",
            tuple(
                (("/compensator", "speed"), ("/compensator", f"ys_{p}_{c}")) for c in ("1x", "2x") for p in ("re", "im")
            ),
            xy=True,
        ),
        View("compensation u_S [m]", tuple(("/compensator", f"us_{p}_1x") for p in ("re", "im"))),
        View("events", log=True),
    ],
}


def signals(name: str) -> set[tuple[str, str]]:
    """Every (topic, field) a layout shows."""
    out: set[tuple[str, str]] = set()
    for v in LAYOUTS[name]:
        for s in v.series:
            out.update(s if v.xy else [s])
    return out


def foxglove(name: str) -> dict:
    """The layout in Foxglove's export format."""
    config: dict[str, dict] = {}
    ids = []
    for i, v in enumerate(LAYOUTS[name]):
        if v.log:
            pid = f"Log!{name}{i}"
            config[pid] = {"searchTerms": [], "minLogLevel": 1, "topicToRender": "/events"}
        elif v.xy:
            pid = f"Plot!{name}{i}"
            (tx, fx), _ = v.series[0]
            config[pid] = {
                "paths": [
                    {"value": f"{ty}.{fy}", "enabled": True, "label": f"{fy} vs {fx}", "xValuePath": f"{tx}.{fx}"}
                    for (tx, fx), (ty, fy) in v.series
                ],
                "xAxisVal": "custom",
                "xAxisPath": {"value": f"{tx}.{fx}", "enabled": True},
                "showLegend": True,
                "legendDisplay": "floating",
                "showXAxisLabels": True,
                "showYAxisLabels": True,
                "foxglovePanelTitle": v.title,
            }
        else:
            pid = f"Plot!{name}{i}"
            config[pid] = {
                "paths": [
                    {"value": f"{t}.{f}", "enabled": True, "timestampMethod": "receiveTime", "label": f}
                    for t, f in v.series
                ],
                "xAxisVal": "timestamp",
                "isSynced": True,
                "showLegend": True,
                "legendDisplay": "floating",
                "showXAxisLabels": True,
                "showYAxisLabels": True,
                "foxglovePanelTitle": v.title,
            }
        ids.append(pid)
    left, right = ids[0::2], ids[1::2]

    def column(panels: list[str]):
        node: str | dict = panels[-1]
        for k in range(len(panels) - 2, -1, -1):
            node = {
                "first": panels[k],
                "second": node,
                "direction": "column",
                "splitPercentage": 100 / (len(panels) - k),
            }
        return node

    return {
        "configById": config,
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": {"speed": 1},
        "layout": {"first": column(left), "second": column(right), "direction": "row", "splitPercentage": 50},
    }


def plotjuggler(name: str) -> str:
    """The layout as PlotJuggler's layout XML (series ``/topic/field``)."""
    root = ET.Element("root")
    tabs = ET.SubElement(root, "tabbed_widget", name="Main Window", parent="main_window")
    tab = ET.SubElement(tabs, "Tab", tab_name=name, containers="1")
    container = ET.SubElement(tab, "Container")
    views = [v for v in LAYOUTS[name] if not v.log]
    left, right = views[0::2], views[1::2]
    row = ET.SubElement(container, "DockSplitter", orientation="|", sizes="0.5;0.5", count="2")
    for col in (left, right):
        split = ET.SubElement(
            row,
            "DockSplitter",
            orientation="-",
            sizes=";".join([f"{1 / len(col):.6f}"] * len(col)),
            count=str(len(col)),
        )
        for v in col:
            area = ET.SubElement(split, "DockArea", name=v.title)
            plot = ET.SubElement(
                area, "plot", style="Lines", mode="XYPlot" if v.xy else "TimeSeries", flip_x="false", flip_y="false"
            )
            ET.SubElement(plot, "range", bottom="0", top="1", left="0", right="1")
            ET.SubElement(plot, "limitY")
            for k, s in enumerate(v.series):
                color = COLORS[k % len(COLORS)]
                if v.xy:
                    (tx, fx), (ty, fy) = s
                    ET.SubElement(
                        plot, "curve", name=f"{ty}/{fy}[{fx}]", curve_x=f"{tx}/{fx}", curve_y=f"{ty}/{fy}", color=color
                    )
                else:
                    ET.SubElement(plot, "curve", name=f"{s[0]}/{s[1]}", color=color)
    ET.SubElement(tabs, "currentTabIndex", index="0")
    ET.SubElement(root, "use_relative_time_offset", enabled="0")
    ET.indent(root)
    return "<?xml version='1.0' encoding='UTF-8'?>\n" + ET.tostring(root, encoding="unicode") + "\n"


def write_layouts(folder: Path | str) -> list[Path]:
    """Every layout in both formats into ``folder`` (made if missing): ``<name>.foxglove.json``,
    ``<name>.plotjuggler.xml``; returns the files written."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for name in LAYOUTS:
        f = folder / f"{name}.foxglove.json"
        f.write_text(json.dumps(foxglove(name), indent=2) + "\n")
        p = folder / f"{name}.plotjuggler.xml"
        p.write_text(plotjuggler(name))
        written += [f, p]
    return written
