"""The nuPlan ego vehicle (Chrysler Pacifica): one shared home for its parameters.

Source: nuplan-devkit ``nuplan/common/actor_state/vehicle_parameters.py:get_pacifica_parameters()``
and ``config/common/scenario_builder/vehicle_parameters/nuplan_vehicle_parameters.yaml``. These are
fixed facts of the dataset (every ego pose is the Pacifica's rear axle), not tunable parameters.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class VehicleParameters:
    """Ego vehicle geometry, metres.

    Attributes:
        width: box width. height: box height.
        front_length: rear axle to front bumper. rear_length: rear axle to rear bumper.
        wheel_base: rear axle to front axle (the kinematic bicycle's L).
        cog_position_from_rear_axle: centre of gravity ahead of the rear axle.
    """

    width: float
    height: float
    front_length: float
    rear_length: float
    wheel_base: float
    cog_position_from_rear_axle: float

    @property
    def length(self) -> float:
        """Bumper to bumper, m (5.176 for the Pacifica)."""
        return self.front_length + self.rear_length

    @property
    def half_width(self) -> float:
        return 0.5 * self.width

    @property
    def rear_axle_to_center(self) -> float:
        """Rear axle to box centre along the heading, m (devkit: (front - rear) / 2 = 1.461)."""
        return 0.5 * (self.front_length - self.rear_length)


PACIFICA = VehicleParameters(
    width=2.297,  # 1.1485 * 2
    height=1.777,
    front_length=4.049,
    rear_length=1.127,
    wheel_base=3.089,
    cog_position_from_rear_axle=1.67,
)
