"""The Tethys vehicle: configuration, model extensions and the equations of motion."""
from pipeline.vehicle.coefficients import VehicleCoefficients
from pipeline.vehicle.config import VehicleConfig, default_vehicle_path, load_vehicle_config
from pipeline.vehicle.extensions import CATALOGUE, NEUTRAL, ModelExtensions
from pipeline.vehicle.model import STATE_INDEX, STATE_NAMES, STATE_UNITS

__all__ = [
    "CATALOGUE", "NEUTRAL", "STATE_INDEX", "STATE_NAMES", "STATE_UNITS", "ModelExtensions",
    "VehicleCoefficients", "VehicleConfig", "default_vehicle_path", "load_vehicle_config",
]
