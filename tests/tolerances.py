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
