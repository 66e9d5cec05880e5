"""chasecam.uncertainty: Gaussians in information form, bearing cones, distances and frames.

Owns the uncertainty model of DESIGN §3 (thesis §4.2.5): :class:`InfoGaussian`
(singular information legal; fusion, covariance intersection, linear maps, vector
sums, marginals, conditionals), :class:`BearingCone` (the hyperbolic case, with plane,
terrain and ellipsoid intersection), batched Bhattacharyya/Mahalanobis/NEES, and the
rotation and geodetic helpers with DESIGN §2 frame names. Depends on numpy, scipy and
pymap3d only; nothing else in chasecam is imported here.
"""

from chasecam.uncertainty.bearing import (
    bearing_from_image_point,
    bearing_from_pixel,
    triangulate,
)
from chasecam.uncertainty.cone import (
    BearingCone,
    NoObservation,
    NoObservationReason,
    density_axis_normalised,
    density_section_normalised,
)
from chasecam.uncertainty.distance import (
    bhattacharyya,
    bhattacharyya_matrix,
    chi2_gate,
    is_nees_consistent,
    mahalanobis_sq_info,
    mahalanobis_sq_matrix,
    mahalanobis_sq_matrix_info,
    nees,
    nees_interval,
    pair_distances_3d,
    stack_moments,
)
from chasecam.uncertainty.frames import (
    R_BC,
    R_NC,
    GeodeticPoint,
    R_NB_from_euler,
    R_to_quat,
    euler_from_R_NB,
    geodetic_to_ned,
    ned_to_geodetic,
    quat_to_R,
    rot_x,
    rot_y,
    rot_z,
)
from chasecam.uncertainty.fusion import covariance_intersection_weight
from chasecam.uncertainty.gaussian import InfoGaussian, SingularInformationError
from chasecam.uncertainty.transforms import joint
from chasecam.uncertainty.unscented import unscented_transform

__all__ = [
    "R_BC",
    "R_NC",
    "BearingCone",
    "GeodeticPoint",
    "InfoGaussian",
    "NoObservation",
    "NoObservationReason",
    "R_NB_from_euler",
    "R_to_quat",
    "SingularInformationError",
    "bearing_from_image_point",
    "bearing_from_pixel",
    "bhattacharyya",
    "bhattacharyya_matrix",
    "chi2_gate",
    "covariance_intersection_weight",
    "density_axis_normalised",
    "density_section_normalised",
    "euler_from_R_NB",
    "geodetic_to_ned",
    "is_nees_consistent",
    "joint",
    "mahalanobis_sq_info",
    "mahalanobis_sq_matrix",
    "mahalanobis_sq_matrix_info",
    "ned_to_geodetic",
    "nees",
    "nees_interval",
    "pair_distances_3d",
    "quat_to_R",
    "rot_x",
    "rot_y",
    "rot_z",
    "stack_moments",
    "triangulate",
    "unscented_transform",
]
