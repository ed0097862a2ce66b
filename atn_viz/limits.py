"""Limits that protect the machine, checked where input is read (docs/formats.md, "Limits").

Each bounds what one file or key may ask for, so hostile or mistaken input is refused with
a message naming the key before any sampling, integration or writing starts.
"""

from __future__ import annotations

#: bytes of one input file (TOML, CSV); larger files are refused before they are read
MAX_FILE_BYTES = 20 * 2**20
#: any number in any file, in its own unit: nothing this tool models comes near it
MAX_MAGNITUDE = 1e12
#: |x|, |y|, |z| of a point: projected survey coordinates (UTM northings ~1e7 m) fit
MAX_COORDINATE_M = 1e8
#: a guideway's length, and any one segment's (200 km; the validator samples every 0.25 m)
MAX_LENGTH_M = 200_000.0
#: a segment, spiral, vertical curve, PVI spacing or point-table chord shorter than this
#: is refused (a design tool's rounding is far coarser; shorter ones divide by ~0)
MIN_LENGTH_M = 1e-3
#: the tightest curve: 1 m radius (a suspended cabin needs tens of metres)
MIN_RADIUS_M = 1.0
#: the steepest grade between control points or in a table: 45°, beyond any guideway
MAX_GRADE = 1.0
#: rows of one kind in one file: PIs, segments, PVIs, bank rows, point-table rows (an
#: exact IFC or LandXML export of a 25 km line chains ~22,000 cant rows)
MAX_ROWS = 100_000
#: a simulation's duration (one day) and its output samples (500,000 samples: a 150 MB
#: CSV and a 220 MB recording, ~1 GB of memory at the peak)
MAX_DURATION_S = 86_400.0
MAX_OUTPUT_SAMPLES = 500_000
#: stations in one station table or beam mesh (``export --step-m``)
MAX_STATIONS = 2_000_000
#: runs in one sweep
MAX_SWEEP_RUNS = 1_000_000
#: cells of one terrain raster (a 5000 × 5000 GeoTIFF: 200 MB as float64), vertices of one
#: LandXML surface, and zones (GeoJSON features) of one site (docs/site.md)
MAX_RASTER_CELLS = 25_000_000
MAX_SURFACE_POINTS = 2_000_000
MAX_ZONES = 10_000
#: vertices of one zone's polygon (all its rings)
MAX_ZONE_VERTICES = 1_000_000
