"""Run by pvpython (ParaView 5.11) under xvfb-run: reads a slidewave result's
XDMF file as a user's ParaView would, prints what it sees as JSON, and renders
the last snapshot coloured by material to a PNG."""
import json
import sys

from paraview import servermanager as sm
from paraview.simple import ColorBy, CreateView, Render, ResetCamera, SaveScreenshot, Show, XDMFReader

xdmf, png = sys.argv[1], sys.argv[2]
reader = XDMFReader(FileNames=[xdmf])
reader.UpdatePipelineInformation()
out = {"times": list(reader.TimestepValues), "steps": []}
for t in out["times"]:
    reader.UpdatePipeline(t)
    grid = sm.Fetch(reader)
    pd = grid.GetPointData()
    n = grid.GetNumberOfPoints()
    out["steps"].append({
        "time": t, "type": grid.GetClassName(), "points": n, "cells": grid.GetNumberOfCells(),
        "arrays": {pd.GetArrayName(i): pd.GetArray(i).GetNumberOfComponents()
                   for i in range(pd.GetNumberOfArrays())},
        "position": [list(grid.GetPoint(k))[:2] for k in (0, n // 2, n - 1)],
        "material": [pd.GetArray("material").GetValue(k) for k in (0, n // 2, n - 1)],
    })
view = CreateView("RenderView")
view.ViewSize = [480, 320]
view.ViewTime = out["times"][-1]
shown = Show(reader, view)
ColorBy(shown, ("POINTS", "material"))
ResetCamera(view)
Render(view)
SaveScreenshot(png, view, ImageResolution=[480, 320])
print(json.dumps(out))
