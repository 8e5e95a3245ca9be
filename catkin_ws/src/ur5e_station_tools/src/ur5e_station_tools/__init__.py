"""ur5e_station_tools: the tooling side of the station (never imported by what a cell runs).

  detector/    the lip detector's data set (rendered by the simulator), its PyTorch networks,
               training, metrics, the torch inference backend and the export to ONNX
  evaluation/  scoring against the simulator's ground truth: tracking sequences and grids, the
               station run's report, the calibration's truth
  scenario.py  the scenario files (scenarios/) the station runner and benchmarks use
"""
