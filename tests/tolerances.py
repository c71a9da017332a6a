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
