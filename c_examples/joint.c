/* Two disks across a horizontal smooth joint with the MSJCM of Mehranpour & Kulatilake (2017, eq. 3): the
 * lower ball is held still, the upper one is driven down onto it at a prescribed speed, and the joint's
 * normal stress is checked against the exact solution of d sigma / du = max(kn_min, B sigma),
 *     sigma(u) = kn_min u                      for u <= 1/B,
 *     sigma(u) = (kn_min / B) exp(B u - 1)     beyond,
 * at a closure u = speed * time (the balls touch at time 0) on both sides of the knee at 1/B. Also: bad
 * parameters and a joint without parameters are refused, naming the field. Exits 0 when every check holds. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rockdem.h"

static const double kn_min = 4e9; /* Pa/m: Table 2's k_n^J */
static const double b = 31e3;     /* 1/m: Table 2's B^J = 31.0 /mm */
static const double speed = 0.01; /* m/s, of the upper ball */
static int checks = 0, failures = 0;

static void check(rd_status status, const char *what) {
    char message[512];
    if (status == RD_OK) {
        return;
    }
    rd_last_error_message(message, sizeof message);
    fprintf(stderr, "%s failed (status %d): %s\n", what, (int)status, message);
    exit(1);
}

static void expect_true(int condition, const char *what) {
    ++checks;
    if (!condition) {
        fprintf(stderr, "FAIL %s\n", what);
        ++failures;
    }
}

/* The call must fail with `want` and a message that contains `needle`. */
static void expect_refused(rd_status got, rd_status want, const char *needle, const char *what) {
    char message[512];
    rd_last_error_message(message, sizeof message);
    ++checks;
    if (got != want || strstr(message, needle) == NULL) {
        fprintf(stderr, "FAIL %s: status %d (expected %d), message '%s' (expected to name '%s')\n", what,
                (int)got, (int)want, message, needle);
        ++failures;
    } else {
        printf("refused %s: %s\n", what, message);
    }
}

static double closed_form(double u) {
    return b * u <= 1.0 ? kn_min * u : kn_min / b * exp(b * u - 1.0);
}

/* Cycles until `time`, then compares the joint contact with the closed form at the closure the motion
 * prescribes; `name` tells the two sides of the knee apart in the output. */
static void compare(rd_world *world, double time, const char *name) {
    rd_joint_contact contact;
    size_t count = 0;
    double t = 0.0, u, sigma, error;
    uint64_t steps = 0;
    check(rd_world_cycle_until(world, time), "rd_world_cycle_until");
    check(rd_world_time(world, &t), "rd_world_time");
    check(rd_world_steps(world, &steps), "rd_world_steps");
    check(rd_world_joint_contact_count(world, &count), "rd_world_joint_contact_count");
    expect_true(count == 1, "one smooth-joint contact");
    check(rd_world_get_joint_contacts(world, &contact, 1, &count), "rd_world_get_joint_contacts");
    u = speed * t;
    sigma = closed_form(u);
    error = fabs(contact.normal_stress / sigma - 1.0);
    printf("steps_%s %llu\n", name, (unsigned long long)steps);
    printf("knee_%s %.17g\n", name, b * u);
    printf("sigma_%s %.17g\n", name, contact.normal_stress);
    printf("closed_form_%s %.17g\n", name, sigma);
    printf("relative_error_%s %.3g\n", name, error);
    expect_true(error <= 1e-9, "the normal stress is the closed form's");
    expect_true(fabs(contact.closure / u - 1.0) <= 1e-9, "the closure is speed * time");
    expect_true(contact.engaged && !contact.bonded && contact.joint == 0, "an engaged, unbonded contact of joint 0");
    /* The joint pushes the upper ball up with the normal stress over the contact's area, and carries no shear. */
    expect_true(fabs(contact.force[1] / (contact.normal_stress * contact.area) - 1.0) <= 1e-12 &&
                    contact.force[0] == 0.0 && contact.force[2] == 0.0 && contact.shear_force == 0.0,
                "the force is the normal stress times the area, along +y");
}

int main(void) {
    const double radius = 1e-3, density = 2650.0;
    /* Touching (gap exactly 0) across the plane y = 0: the closure counts from time 0. */
    const double positions[4] = {0.0, -radius, 0.0, radius};
    const double radii[2] = {radius, radius}, densities[2] = {density, density};
    const double velocities[4] = {0.0, 0.0, 0.0, -speed};
    const double origin[2] = {0.0, 0.0};
    uint64_t ids[2];
    size_t index = 99;
    rd_joint_params params, bad;
    rd_world *world = NULL;

    check(rd_world_new(2, 1, &world), "rd_world_new");
    check(rd_world_add_balls(world, 2, positions, 4, radii, densities, ids), "rd_world_add_balls");
    check(rd_world_set_velocities(world, velocities, 4), "rd_world_set_velocities");
    /* Fixed balls keep the velocity they were given: the lower one still, the upper one driven down. */
    check(rd_world_set_fixity(world, ids[0], true, true), "rd_world_set_fixity");
    check(rd_world_set_fixity(world, ids[1], true, true), "rd_world_set_fixity");
    /* Nothing limits the timestep of fixed balls but the largest one (1 ms); a thousand steps show the
     * exact closure update holding over many of them. */
    check(rd_world_set_fixed_timestep(world, 1e-5), "rd_world_set_fixed_timestep");

    expect_refused(rd_world_add_joint(world, origin, 2, 0.0, 0.0, 0.0, &index), RD_INVALID_ARGUMENT,
                   "joint.params", "a joint before rd_world_set_smooth_joint");

    check(rd_joint_params_default(&params), "rd_joint_params_default");
    params.kn_min = kn_min;
    params.B = b;
    params.ks = 1e9;
    params.mu = 0.5;
    check(rd_world_set_smooth_joint(world, &params), "rd_world_set_smooth_joint");
    bad = params;
    bad.kn_min = 0.0;
    expect_refused(rd_world_set_smooth_joint(world, &bad), RD_INVALID_ARGUMENT, "kn_min",
                   "kn_min = 0");
    bad.kn_min = -4e9;
    expect_refused(rd_world_set_smooth_joint(world, &bad), RD_INVALID_ARGUMENT, "kn_min",
                   "kn_min < 0");

    check(rd_world_set_joint_rule(world, RD_JOINT_REGULAR), "rd_world_set_joint_rule");
    /* dip 0: the horizontal plane y = 0, normal +y; extent 0: persistent. */
    check(rd_world_add_joint(world, origin, 2, 0.0, 0.0, 0.0, &index), "rd_world_add_joint");
    expect_true(index == 0, "the first joint has index 0");

    /* Half the knee's closure, then three times it. */
    compare(world, 0.5 / b / speed, "linear");
    compare(world, 3.0 / b / speed, "exponential");

    rd_world_free(world);
    printf("%d checks, %d failed\n", checks, failures);
    return failures == 0 ? 0 : 1;
}
