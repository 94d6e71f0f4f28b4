/* tao/kin.h — kinematics of one AgiBot G1 7-DoF arm behind a C ABI.
 *
 * Implementation: C++17 with fixed-size Eigen, no heap, no exceptions (firmware/kinematics/src).
 * Every number of the arm (joint origins, axes, limits, the fixed torso pose, sensor and tool frames,
 * tool inertials) comes from the URDF through a table generated at build time; nothing is typed twice.
 *
 * Frames and conventions
 *   - "base": the URDF's base_link (robot root, z up, gravity = -9.81 m/s^2 along -z). The waist lift and
 *     pitch (and the head) are fixed at the pose documented in the URDF, so base -> arm base is constant.
 *   - Poses are (R, p): R row-major 3x3 [-], p [m]; both give frame F in the base frame (T_base_F).
 *   - Jacobians are 6x7 row-major, geometric, in the base frame: rows 0..2 the linear velocity [m/s] of
 *     the frame's origin, rows 3..5 the angular velocity [rad/s]; column j is joint j (0-based, joint1..7).
 *   - A twist is (v [m/s], w [rad/s]) in the base frame, of the chosen frame's origin.
 *   - Joint values q [rad], joint velocities qd [rad/s].
 *
 * Every function is reentrant and allocation-free; inputs may be NaN and are checked at the door.
 */
#ifndef TAO_KIN_H
#define TAO_KIN_H

#ifdef __cplusplus
extern "C" {
#endif

#define TAO_KIN_NJ 7

typedef enum { TAO_ARM_RIGHT = 0, TAO_ARM_LEFT = 1, TAO_ARM_COUNT = 2 } tao_arm_t;

/* Tools of the paper's tasks (Section V-A), each with a frame, mass, CoM and inertia in the URDF. */
typedef enum {
  TAO_TOOL_NONE = 0, /* bare flange + sensor: the tool frame is the sensor frame */
  TAO_TOOL_GRIPPER,
  TAO_TOOL_PEELER,
  TAO_TOOL_ERASER,
  TAO_TOOL_KNIFE,
  TAO_TOOL_COUNT
} tao_tool_t;

typedef enum {
  TAO_FRAME_FLANGE = 0, /* arm link 7 */
  TAO_FRAME_SENSOR,     /* wrist 6-axis F/T sensor measurement frame */
  TAO_FRAME_TOOL,       /* tool centre point of the mounted tool */
  TAO_FRAME_COUNT
} tao_frame_t;

typedef enum {
  TAO_KIN_OK = 0,
  TAO_KIN_EINVAL = 1,        /* NaN/Inf or out-of-range input, bad enum: outputs untouched */
  TAO_KIN_SINGULAR = 2,      /* result valid and bounded, but the configuration is near singular (damped) */
  TAO_KIN_UNREACHABLE = 3,   /* position IK: target outside the workspace; q_out is the closest found */
  TAO_KIN_NOT_CONVERGED = 4, /* position IK: iteration budget spent; q_out is the best found */
} tao_kin_status_t;

typedef struct {
  double R[9]; /* row-major rotation [-] */
  double p[3]; /* position [m] */
} tao_pose_t;

/* One joint of the chain, as the URDF gives it. */
typedef struct {
  tao_pose_t origin;   /* T_parent_joint at q = 0 */
  double axis[3];      /* unit axis in the joint frame [-] */
  double lower, upper; /* position limits [rad] */
  double velocity;     /* velocity limit [rad/s] */
  double effort;       /* effort limit [Nm] */
} tao_kin_joint_t;

/* Inertial of a rigid body [kg], CoM [m] and inertia about the CoM [kg m^2] in a stated frame. */
typedef struct {
  double mass;
  double com[3];
  double inertia[6]; /* ixx, iyy, izz, ixy, ixz, iyz */
} tao_inertial_t;

/* A tool's parallel gripper, from the prismatic finger joints of its URDF (both fingers move symmetrically:
 * opening = the distance between the pads = the sum of the finger joints). All zero for a tool without one. */
typedef struct {
  double opening_max; /* largest opening [m]: the sum of the fingers' upper limits (0 = no gripper) */
  double rate_max;    /* opening rate with both fingers at their velocity limits [m/s] */
  double force_max;   /* a finger drive's force limit (the grasp force) [N] */
} tao_kin_gripper_t;

/* A complete chain: base -> arm base -> 7 joints -> flange -> sensor -> tool. A plain value
 * (no pointers), filled from the generated table by tao_kin_chain_init(). */
typedef struct {
  tao_arm_t arm;
  tao_tool_t tool;
  tao_pose_t T_base_armbase;        /* fixed torso pose included */
  tao_kin_joint_t joint[TAO_KIN_NJ];
  tao_pose_t T_flange_sensor;       /* link 7 -> F/T sensor frame */
  tao_pose_t T_sensor_tool;         /* sensor frame -> tool centre point */
  tao_inertial_t tool_inertial;     /* everything the sensor carries (mount + tool), in the sensor frame */
  tao_kin_gripper_t gripper;        /* the tool's fingers (zeros: none) */
} tao_kin_chain_t;

/* Fill `chain` for an arm and tool. TAO_KIN_EINVAL for bad enums. */
int tao_kin_chain_init(tao_kin_chain_t *chain, tao_arm_t arm, tao_tool_t tool);

/* Forward kinematics of `frame`: T_base_frame. */
int tao_kin_fk(const tao_kin_chain_t *chain, const double q[TAO_KIN_NJ], tao_frame_t frame,
               tao_pose_t *T_base_frame);

/* Geometric Jacobian of `frame` (row-major 6x7, base frame, see top). May also return the pose. */
int tao_kin_jacobian(const tao_kin_chain_t *chain, const double q[TAO_KIN_NJ], tao_frame_t frame,
                     double J[6 * TAO_KIN_NJ], tao_pose_t *T_base_frame /* nullable */);

/* Damped-least-squares velocity IK: qd = J^T (J J^T + lambda^2 I)^-1 twist + null-space terms.
 * The damping rule and bounds are documented in the implementation and in the tests. */
typedef struct {
  double lambda_max;      /* damping at the singularity [-] (m or rad units, per row weighting below) */
  double sigma_threshold; /* smallest singular value below which damping rises [-] */
  double k_posture;       /* null-space gain towards q_posture [1/s] */
  double q_posture[TAO_KIN_NJ]; /* preferred posture [rad] */
  double k_limit;         /* null-space joint-limit avoidance gain [1/s] */
  double qd_max;          /* per-joint clamp on the result [rad/s]; <= the URDF velocity limits */
} tao_kin_dls_params_t;

typedef struct {
  double sigma_min; /* smallest singular value of J at q [-] */
  double lambda;    /* damping used [-] */
  int clamped;      /* 1 if any joint velocity was clamped to qd_max */
} tao_kin_dls_info_t;

int tao_kin_dls_velocity(const tao_kin_chain_t *chain, const double q[TAO_KIN_NJ], tao_frame_t frame,
                         const double twist[6], const tao_kin_dls_params_t *params,
                         double qd[TAO_KIN_NJ], tao_kin_dls_info_t *info /* nullable */);

/* Iterative position-level IK for a target pose of `frame`, from q_init, within joint limits. */
typedef struct {
  int max_iter;       /* iteration budget */
  double tol_pos;     /* [m] */
  double tol_rot;     /* [rad] */
} tao_kin_ik_params_t;

typedef struct {
  int iterations;
  double err_pos; /* final position error [m] */
  double err_rot; /* final rotation error [rad] */
} tao_kin_ik_info_t;

int tao_kin_ik_position(const tao_kin_chain_t *chain, const double q_init[TAO_KIN_NJ], tao_frame_t frame,
                        const tao_pose_t *T_base_target, const tao_kin_ik_params_t *params,
                        double q_out[TAO_KIN_NJ], tao_kin_ik_info_t *info /* nullable */);

/* Rotation-vector error log(R_a R_b^T) [rad] (so that R_a ~= exp(e) R_b), by tao/kin_math.h's SO(3) log. */
void tao_kin_rotvec_error(const double R_a[9], const double R_b[9], double e[3]);

#ifdef __cplusplus
}
#endif
#endif /* TAO_KIN_H */
