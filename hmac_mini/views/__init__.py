"""Pictures, all through rerun-sdk: the only part of hmac_mini that imports rerun.

* :mod:`.recording`: open a recording that is saved to ``build/NAME.rrd`` (headless) and,
  when asked and a display exists, also shown in the live viewer.
* :mod:`.draw`: the planar world (z up), the vehicle, paths, the wind field and time series.
* :mod:`.readback`: read a saved recording back (for tests and for checking a claim).
* :mod:`.stills`: one view of a saved recording as a still figure in the page (rerun, headless).
* :mod:`.tables`: tables shown as tables (HTML in the book, aligned text in a terminal).
"""

from hmac_mini.views.recording import Recording, open_recording
from hmac_mini.views.draw import (
    log_flight_path, log_reference, log_vehicle_animation, log_series, log_wind_field,
    log_fans, flight_colors,
)
from hmac_mini.views.readback import entity_paths, read_scalars
from hmac_mini.views.stills import figure
from hmac_mini.views.tables import show_markdown, show_table

__all__ = [
    "Recording", "open_recording", "log_flight_path", "log_reference", "log_vehicle_animation",
    "log_series", "log_wind_field", "log_fans", "flight_colors", "entity_paths", "read_scalars", "figure", "show_table",
    "show_markdown",
]
