"""Every tolerance of the test suite, one place per package. Tight; fix test data before loosening one."""

# controller: kinematics
FK_POSITION_M = 1e-9  # MuJoCo vs pinocchio, and tool0 at zero joints (issue 2)
FK_ROTATION_RAD = 1e-9
IK_JOINT_RAD = 1e-8  # the original configuration is among the IK solutions (issue 2)
IK_POSE_M = 1e-9  # every IK solution reproduces the pose
PHOME_MM = 0.01  # thesis's pHome in the base, printed to 0.01 mm (reference section 2)
SERVO_LAG_S = (0.001, 0.010)  # "a servo lag of a few milliseconds" (issue 2)

# twin: scene
TARGET_MIN_AREA_PX = 4000  # thesis's acceptance area (MATLAB appendix A.4)
GREY_THRESHOLD = 0.6 * 255  # thesis's binarisation level

# vision
PROJECTION_PX = 1e-9  # our projection vs cv2.projectPoints (issue 3)
UNDISTORT_REPROJECTED_PX = 1e-6  # normalize_pixel, reprojected, over the whole image
TRIANGULATION_NOISE_FREE_MM = 1e-6
DEPTH_RMS_REL = 0.15  # empirical depth RMS vs Z^2/(f B) sigma_d
CENTROID_PX = 0.05  # sub-pixel centroid of a 5000 px disc

# twin: cameras and calibration (issue 5)
CENTROID_VS_SILHOUETTE_PX = 0.3  # rendered blob centroid vs the exact centroid of the sphere's image
RENDERERS_AGREE_PX = 0.5
MARKER_PX = 0.1  # rendered marker centroids vs cv2.projectPoints of their outline
CALIB_FOCAL_REL = 0.005
CALIB_PRINCIPAL_PX = 2.0
CALIB_BASELINE_MM = 0.5
CALIB_ROTATION_DEG = 0.1
CALIB_RMS_PX = 0.3
SKEW_DISPLACEMENT_PX = 1.0

# twin: the pose target rendered (issue 26), 1280 x 960, ideal lenses, 1.1-1.8 m, tilt 0-45 deg
TAG_CORNER_PX = 1.0  # cv2.aruco's corners (sub-pixel) vs cv2.projectPoints of the true corners (measured: tags <= 0.56,
# a ChArUco board's interpolated chessboard corners <= 0.96)
TAG_ROTATION_DEG = 1.5  # stereo_pose vs the truth, tilted (the goal, p95 < 1 deg, is the benchmark's figure)
TAG_FACE_ON_DEG = 3.0  # tilt under 8 deg: the two IPPE solutions nearly tie (research: p95 1.1-2.6 deg; measured 1.6)
TAG_POSITION_MM = 10.0  # the tag's centre, stereo (measured: up to about 5 mm face-on)
