/* The comparison of figure 6 of Mehranpour & Kulatilake (2017) through the C API: a bonded 2D specimen from a
 * micro-parameter file, cut at mid-height by a saw-cut smooth joint (the SJCM: k_n 10 GPa/m, k_s 2 GPa/m,
 * mu 0.5, B = 0, no joint bonds), sheared under sigma_n = 1 MPa at 0.2 m/s, once with the regular rule and
 * once with Joint Sides Checking. Under the regular rule, balls that slide past the joint plane meet as
 * ordinary contacts and interlock, breaking bonds along the joint; under JSC every contact across the joint
 * stays a smooth joint and slides at mu sigma_n.
 *
 * Checked once the shear displacement is past the smallest ball diameter (1 mm, where interlocking begins):
 * JSC's residual shear stress, read from the box as the paper reads it, is within 10% of mu sigma_n =
 * 0.5 MPa, and the regular rule breaks more bonds than JSC. The joint's own residual shear stress is printed
 * beside it but not held to 10%: it reads lower, since a contact that forms as two balls pass one another
 * across the joint starts unloaded and slides only after mu sigma_n / k_s = 0.25 mm of slip, a fifth of a
 * ball's passage. Checked at any displacement (a short run, as under valgrind): each run's curve, handed to
 * the curve callback, agrees with its run record and with the result. Exits 0 when every check holds.
 * Usage: shear MICRO.toml [SHEAR_DISPLACEMENT_M [THREADS]]   (defaults 1.5e-3 m, 1 thread) */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "rockdem.h"

static const double sigma_n = 1e6; /* Pa */
static const double mu_j = 0.5;
static const double d_min = 1e-3; /* m: the smallest ball diameter of figure 6 */
static int checks = 0, failures = 0;

static int failed(rd_status status, const char *what) {
    char message[1024];
    if (status == RD_OK) {
        return 0;
    }
    rd_last_error_message(message, sizeof message);
    fprintf(stderr, "%s failed (status %d): %s\n", what, (int)status, message);
    return 1;
}

static void expect_true(int condition, const char *what) {
    ++checks;
    if (!condition) {
        fprintf(stderr, "FAIL %s\n", what);
        ++failures;
    }
}

/* What the curve callback saw of the runs' curves. */
typedef struct {
    size_t calls, run, points;
    double total;         /* the shear displacement asked for */
    double last;          /* shear displacement of the last point */
    double tail_joint_tau; /* mean joint shear stress over the last fifth of `total` */
} curve_summary;

static void on_curve(size_t run, const rd_shear_point *points, size_t count, void *user) {
    curve_summary *s = (curve_summary *)user;
    double sum = 0.0;
    size_t i, tail = 0;
    for (i = 0; i < count; ++i) {
        if (points[i].shear_displacement >= 0.8 * s->total) {
            sum += points[i].joint_shear_stress;
            ++tail;
        }
    }
    ++s->calls;
    s->run = run;
    s->points = count;
    s->last = count > 0 ? points[count - 1].shear_displacement : 0.0;
    s->tail_joint_tau = tail > 0 ? sum / (double)tail : 0.0;
}

/* One run under `rule` at sigma_n to `displacement`; prints its numbers under `name`. */
static int shear(const rd_specimen *specimen, const rd_joint_params *joint, uint32_t rule, const char *name,
                 double displacement, rd_shear_run *run) {
    rd_shear_options options;
    rd_shear_result result;
    curve_summary curve = {0, 99, 0, 0.0, 0.0, 0.0};
    result.struct_size = sizeof result;
    curve.total = displacement;
    if (failed(rd_shear_options_default(&options), "rd_shear_options_default")) {
        return 1;
    }
    options.normal_stresses = &sigma_n;
    options.normal_stress_count = 1;
    options.shear_displacement = displacement;
    /* Stop at `displacement`, short as it may be (0.1 mm under valgrind), not past the joint's slip. */
    options.slip_multiple = 0.0;
    options.shear_velocity = 0.2;
    options.rule = rule;
    options.runs_out = run;
    options.curve = on_curve;
    options.curve_user = &curve;
    if (failed(rd_test_direct_shear(specimen, joint, &options, &result), "rd_test_direct_shear")) {
        return 1;
    }
    printf("%s_residual_shear %.17g\n%s_joint_residual_shear %.17g\n", name, run->residual_shear, name,
           run->joint_residual_shear);
    printf("%s_peak_shear %.17g\n%s_breaks %llu\n%s_breaks_near_joint %llu\n%s_points %llu\n", name,
           run->peak_shear, name, (unsigned long long)(run->breaks_tension + run->breaks_shear), name,
           (unsigned long long)run->breaks_near_joint, name, (unsigned long long)run->curve_points);

    expect_true(curve.calls == 1 && curve.run == 0, "the curve callback is called once, for run 0");
    expect_true(curve.points == run->curve_points && curve.points > 0, "the curve has the run's points");
    expect_true(curve.last >= displacement && run->shear_displacement == displacement,
                "the curve reaches the shear displacement, and the run reports it");
    expect_true(fabs(curve.tail_joint_tau - run->joint_residual_shear) <= 1e-12 * fabs(run->joint_residual_shear),
                "the joint residual shear is the curve's mean over its last fifth");
    expect_true(run->normal_stress == sigma_n, "the run is at the normal stress asked for");
    expect_true(result.runs == 1 && result.breaks_tension == run->breaks_tension &&
                    result.breaks_shear == run->breaks_shear && result.steps == run->steps,
                "the result's totals are the run's");
    expect_true(isnan(result.friction_angle_rad) && isnan(result.cohesion) &&
                    isnan(result.joint_friction_angle_rad),
                "one normal stress fits no friction angle (NaN)");
    return 0;
}

int main(int argc, char **argv) {
    rd_micro *micro = NULL;
    rd_specimen *specimen = NULL;
    rd_joint_params joint;
    rd_shear_run regular, jsc;
    double displacement = argc > 2 ? atof(argv[2]) : 1.5e-3;
    size_t threads = argc > 3 ? (size_t)atoi(argv[3]) : 1;
    int status = 1;

    if (argc < 2) {
        fprintf(stderr, "usage: %s MICRO.toml [SHEAR_DISPLACEMENT_M [THREADS]]\n", argv[0]);
        return 2;
    }
    if (failed(rd_micro_load(argv[1], &micro), "rd_micro_load") ||
        failed(rd_specimen_generate(micro, 2, threads, &specimen), "rd_specimen_generate") ||
        failed(rd_joint_params_default(&joint), "rd_joint_params_default")) {
        goto done;
    }
    /* Figure 6's smooth joint. */
    joint.kn_min = 10e9;
    joint.B = 0.0;
    joint.ks = 2e9;
    joint.mu = mu_j;
    if (shear(specimen, &joint, RD_JOINT_REGULAR, "regular", displacement, &regular) ||
        shear(specimen, &joint, RD_JOINT_JSC, "jsc", displacement, &jsc)) {
        goto done;
    }
    if (displacement > d_min) {
        double box = jsc.residual_shear / (mu_j * sigma_n), own = jsc.joint_residual_shear / (mu_j * sigma_n);
        printf("jsc_residual_over_mu_sigma %.6f\njsc_joint_residual_over_mu_sigma %.6f\n", box, own);
        expect_true(fabs(box - 1.0) <= 0.1, "JSC slides at mu sigma_n within 10%");
        expect_true(regular.breaks_tension + regular.breaks_shear > jsc.breaks_tension + jsc.breaks_shear,
                    "the regular rule breaks more bonds than JSC");
    }
    printf("%d checks, %d failed\n", checks, failures);
    status = failures == 0 ? 0 : 1;
done:
    rd_specimen_free(specimen);
    rd_micro_free(micro);
    return status;
}
