"""Stated anatomical and implant dimensions of the bundled specimens.

All lengths in metres, angles in radians, right knee in the specimen frame
(REP 103: x anterior, y left = medial for a right knee, z superior; origin
at the midpoint of the epicondyles, so the joint line lies at
``z = -distal_radius`` below it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class KneeDimensions:
    """Dimensions from which every bundled mesh is generated.

    ``*_xz_m`` pairs are sagittal-plane (x, z) points; ``*_y_m`` are
    medial-lateral offsets (+y medial for the right knee).

    ================================  ===========  ==========================================
    field                             value        source / rationale
    ================================  ===========  ==========================================
    femoral_width_m                   0.070        ML width of a mid-size femoral component
                                                   (brief: ~70 mm; size-4/5 systems 68-72 mm)
    posterior_centre_xz_m             (-.004, 0)   posterior condylar circle centred on the
                                                   transepicondylar axis (flexion-facet
                                                   centre); lenhart2015 epicondyle
                                                   attachments (METHODS A1) lie at x = -1..2 mm
    posterior_radius_m                0.020        J-curve posterior (flexion) radius;
                                                   typical 19-22 mm
    distal_radius_m                   0.038        J-curve distal (extension) radius;
                                                   typical 35-45 mm
    jcurve_transition_rad             -15 deg      flexion at which contact passes from the
                                                   distal to the posterior arc
    flange_tilt_rad                   5 deg        anterior flange leans posteriorly going up
    flange_top_z_m                    0.035        anterior flange height 56 mm above the
                                                   distal condyles
    condyle_y_m                       0.0225       condyle centre lines at +/-22.5 mm
                                                   (70 mm width, 17 mm box)
    condyle_coronal_radius_m          0.030        coronal condyle radius (TKA, 25-35 mm)
    trochlear_groove_depth_m          0.005        groove depth below the facet line
    trochlear_groove_y_m              -0.002       groove lateralised by 2 mm
    trochlear_groove_sigma_m          0.007        groove half-width (Gaussian sigma)
    lateral_facet_lift_m              0.0015       lateral trochlear facet higher
    femoral_thickness_{d,p,a}_m       .009 .008    distal, posterior, anterior thickness of
                                      .006         the component (sets the bone cuts)
    box_width_m                       0.017        PS intercondylar box width
    box_roof_z_m                      0.002        box roof 22.6 mm above the distal surface
    box_front_x_m                     0.015        anterior end of the box opening
    cam_centre_xz_m / cam_radius_m    (-.017,      PS cam between the posterior condyles,
                                      -.001) .005  3 mm behind the post at extension
    cr_notch_width_m / roof_z / front 0.018 .003   CR intercondylar notch (no box),
                                      .012         roof 23.6 mm above the distal surface
    insert_ml_width_m / ap_depth_m    0.074 .050   tibial insert outline (rounded rectangle)
    insert_centre_x_m                 -0.002       insert centred slightly posterior
    insert_thickness_m                0.010        minimum thickness at the dish bottoms
                                                   (brief: 10 mm)
    insert_sagittal_radius_m          0.050        PS dish; > distal radius (less conforming)
    cr_insert_sagittal_radius_m       0.065        CR dish, flatter to allow rollback
    insert_coronal_radius_m           0.033        dish coronal radius, 1.1 x condyle radius
    insert_rim_height_m               0.006        rim rise above the dish bottom (cap)
    post_{width,length,height}_m      .015 .016    PS post: 1 mm clearance each side in the
                                      .017         box, 17 mm above the dish bottom
    post_centre_x_m                   -0.001       post centred 1 mm behind the knee centre
    button_diameter_m                 0.035        domed patellar button (brief: ~35 mm)
    button_dome_height_m              0.0085       dome height (brief: 8-9 mm), 1 mm rim
    anatomic_{ml,is}_m                .040 .032    anatomic (asymmetric) patellar component
    anatomic_ridge_y_m                0.003        median ridge 3 mm medial of centre
    anatomic_lateral/medial_facet_rad 20, 25 deg   lateral facet longer and flatter; ridge
                                                   8.5 mm above the rim like the dome
    patella_{ml,is}_m                 .045 .045    patella outline (adult 40-50 mm)
    patella_resected_thickness_m      0.014        bone left after resurfacing (12-15 mm)
    patella_natural_thickness_m       0.024        natural patella thickness (22-26 mm)
    patella_articular_ml/is_fraction  .95 .75      natural patellar cartilage: 43 mm wide and
                                                   34 mm high (the distal apex is bare)
    patella_articular_top_rim_m       0.0018       its top edge below the superior pole
    patella_centre_z_m                0.012        patella centre at full extension; gives a
                                                   patellar tendon of ~45 mm (METHODS sec. 3:
                                                   ~40 mm; A1 slack 41-52 mm)
    femur_shaft_radius_m              0.0145       femoral shaft (diameter ~29 mm)
    epicondylar_half_width_m          0.041        epicondyles at +/-41 mm (82 mm width;
                                                   lenhart sMCL/LCL origins at 40 / 36 mm)
    tibia_shaft_half_ml/ap_m          .016 .014    tibial shaft cross-section
    fixture_offset_m                  0.200        bones cut 20 cm from the joint line
                                                   (METHODS sec. 6)
    hip_centre_m                      (0, .045,    femur length 0.43 m, 6 deg between shaft
                                      .43)         and mechanical axis
    ankle_centre_m                    (0, 0,       tibia length 0.40 m
                                      -.40)
    cartilage_thickness_m             0.0025       femoral/tibial/patellar cartilage layer
                                                   (METHODS A4: 3 mm nominal for both layers)
    natural_notch_{width,roof,front}  .020 .003    natural intercondylar notch (width
                                      .010         18-22 mm, height 20-27 mm)
    meniscus_height_m                 0.006        peripheral meniscal height (5-7 mm)
    bone_density_kg_per_m3            1500         whole-bone mean (cortex, cancellous bone
                                                   and marrow), for mass and inertia
    ================================  ===========  ==========================================
    """

    femoral_width_m: float = 0.070
    posterior_centre_xz_m: tuple[float, float] = (-0.004, 0.0)
    posterior_radius_m: float = 0.020
    distal_radius_m: float = 0.038
    jcurve_transition_rad: float = math.radians(-15.0)
    flange_tilt_rad: float = math.radians(5.0)
    flange_top_z_m: float = 0.035
    condyle_y_m: float = 0.0225
    condyle_coronal_radius_m: float = 0.030
    trochlear_groove_depth_m: float = 0.005
    trochlear_groove_y_m: float = -0.002
    trochlear_groove_sigma_m: float = 0.007
    lateral_facet_lift_m: float = 0.0015
    femoral_thickness_distal_m: float = 0.009
    femoral_thickness_posterior_m: float = 0.008
    femoral_thickness_anterior_m: float = 0.006
    box_width_m: float = 0.017
    box_roof_z_m: float = 0.002
    box_front_x_m: float = 0.015
    cam_centre_xz_m: tuple[float, float] = (-0.017, -0.001)
    cam_radius_m: float = 0.005
    cr_notch_width_m: float = 0.018
    cr_notch_roof_z_m: float = 0.003
    cr_notch_front_x_m: float = 0.012
    insert_ml_width_m: float = 0.074
    insert_ap_depth_m: float = 0.050
    insert_centre_x_m: float = -0.002
    insert_thickness_m: float = 0.010
    insert_sagittal_radius_m: float = 0.050
    cr_insert_sagittal_radius_m: float = 0.065
    insert_coronal_radius_m: float = 0.033
    insert_rim_height_m: float = 0.006
    post_width_m: float = 0.015
    post_length_m: float = 0.016
    post_height_m: float = 0.017
    post_centre_x_m: float = -0.001
    button_diameter_m: float = 0.035
    button_dome_height_m: float = 0.0085
    anatomic_ml_m: float = 0.040
    anatomic_is_m: float = 0.032
    anatomic_ridge_y_m: float = 0.003
    anatomic_lateral_facet_rad: float = math.radians(20.0)
    anatomic_medial_facet_rad: float = math.radians(25.0)
    patella_ml_m: float = 0.045
    patella_is_m: float = 0.045
    patella_resected_thickness_m: float = 0.014
    patella_natural_thickness_m: float = 0.024
    patella_articular_ml_fraction: float = 0.95
    patella_articular_is_fraction: float = 0.75
    patella_articular_top_rim_m: float = 0.0018
    patella_centre_z_m: float = 0.012
    femur_shaft_radius_m: float = 0.0145
    epicondylar_half_width_m: float = 0.041
    tibia_shaft_half_ml_m: float = 0.016
    tibia_shaft_half_ap_m: float = 0.014
    fixture_offset_m: float = 0.200
    hip_centre_m: tuple[float, float, float] = (0.0, 0.045, 0.43)
    ankle_centre_m: tuple[float, float, float] = (0.0, 0.0, -0.40)
    cartilage_thickness_m: float = 0.0025
    natural_notch_width_m: float = 0.020
    natural_notch_roof_z_m: float = 0.003
    natural_notch_front_x_m: float = 0.010
    meniscus_height_m: float = 0.006
    bone_density_kg_per_m3: float = 1500.0

    # ------------------------------------------------------------ derived
    @property
    def distal_centre_xz_m(self) -> tuple[float, float]:
        """Centre of the distal arc, internally tangent to the posterior arc."""
        cx, cz = self.posterior_centre_xz_m
        d = self.distal_radius_m - self.posterior_radius_m
        t = self.jcurve_transition_rad
        return (cx - d * math.sin(t), cz + d * math.cos(t))

    @property
    def joint_line_z_m(self) -> float:
        """Height of the distal-most femoral point (the joint line), m."""
        return self.distal_centre_xz_m[1] - self.distal_radius_m
