/*
 * Task-space control of the seed's arm (rp3) on the controller: Jacobian transpose with
 * gravity compensation (docs/embedded.md),
 *
 *     u = J_v(theta)^T K (x_target - x_tip(theta)) - D dtheta + g(theta)
 *
 * J_v: rows 0-2 of rp3_tip_jacobian (the tip's linear velocity); g: rp3_gravity, the u that
 * holds the arm still.  With gravity cancelled the spring K pulls the tip to the target and
 * D damps every joint, also the self-motion of this redundant arm (6 joints, a planar tip).
 * task_space_run stands in for the real arm: rp3_forward_dynamics and semi-implicit Euler.
 */
#include "task_space.h"

/* One control step: u for the state (theta, dtheta), and the tip's error target - x_tip. */
int task_space_tick(const rp3_params *p, const rp3_real target[3], const rp3_real theta[rp3_NDOF],
                    const rp3_real dtheta[rp3_NDOF], rp3_real u[rp3_NDOF], rp3_real error[3])
{
    rp3_real tip[3], rotation[9], jacobian[6 * rp3_NDOF], force[3];
    int i, j, status;

    status = rp3_tip_pose(p, theta, tip, rotation);
    if (status == rp3_OK) status = rp3_tip_jacobian(p, theta, jacobian);
    if (status == rp3_OK) status = rp3_gravity(p, theta, u);  /* u = g(theta) */
    if (status != rp3_OK) return status;
    for (i = 0; i < 3; ++i) {
        error[i] = target[i] - tip[i];
        force[i] = TASK_SPACE_K * error[i];  /* the spring's force on the tip, base frame */
    }
    for (j = 0; j < rp3_NDOF; ++j) {  /* u += J_v^T force - D dtheta */
        rp3_real uj = -TASK_SPACE_D * dtheta[j];
        for (i = 0; i < 3; ++i) uj += jacobian[i * rp3_NDOF + j] * force[i];
        u[j] += uj;
    }
    return rp3_OK;
}

/* steps control steps of the closed loop from (theta, dtheta), in place; error: the tip's
 * error after the last one (steps = 0: at the state given). */
int task_space_run(const rp3_params *p, const rp3_real target[3], unsigned steps,
                   rp3_real theta[rp3_NDOF], rp3_real dtheta[rp3_NDOF], rp3_real error[3])
{
    rp3_real u[rp3_NDOF], ddtheta[rp3_NDOF], tip[3], rotation[9];
    unsigned k;
    int i, status;

    for (k = 0; k < steps; ++k) {
        status = task_space_tick(p, target, theta, dtheta, u, error);
        if (status == rp3_OK) status = rp3_forward_dynamics(p, theta, dtheta, u, ddtheta);
        if (status != rp3_OK) return status;
        for (i = 0; i < rp3_NDOF; ++i) {
            dtheta[i] += TASK_SPACE_DT * ddtheta[i];
            theta[i] += TASK_SPACE_DT * dtheta[i];
        }
    }
    status = rp3_tip_pose(p, theta, tip, rotation);
    if (status != rp3_OK) return status;
    for (i = 0; i < 3; ++i) error[i] = target[i] - tip[i];
    return rp3_OK;
}
