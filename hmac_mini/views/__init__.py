"""Pictures, all through rerun-sdk: the only part of hmac_mini that imports rerun.

* :mod:`.recording`: open a recording that is saved to ``build/NAME.rrd`` (headless) and,
  when asked and a display exists, also shown in the live viewer.
* :mod:`.draw`: the planar world (z up), the vehicle, paths, the wind field and time series.
* :mod:`.readback`: read a saved recording back (for tests and for checking a claim).
"""

from hmac_mini.views.recording import Recording, open_recording
from hmac_mini.views.draw import (
    log_flight_path, log_reference, log_vehicle_animation, log_series, log_wind_field,
    log_fans, flight_colors,
)
from hmac_mini.views.readback import entity_paths, read_scalars

__all__ = [
    "Recording", "open_recording", "log_flight_path", "log_reference", "log_vehicle_animation",
    "log_series", "log_wind_field", "log_fans", "flight_colors", "entity_paths", "read_scalars",
]
