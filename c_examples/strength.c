/* Strength tests through the C API on a 2D specimen from a micro-parameter file: the biaxial test at three
 * confining stresses with its Mohr-Coulomb fit, the Brazilian test on the disc, and a host-made compression
 * of a copy of the specimen's world between two platens of its own, reading platen forces, bonds and the
 * bond-break log. Usage: strength MICRO.toml [STRAIN_RATE] (a faster loading for a run under valgrind). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "rockdem.h"

static int failed(rd_status status, const char *what) {
    char message[1024];
    if (status == RD_OK) {
        return 0;
    }
    rd_last_error_message(message, sizeof message);
    fprintf(stderr, "%s failed (status %d): %s\n", what, (int)status, message);
    return 1;
}

/* Counts the recorded points the kernel reports while a test runs. */
static void count_point(const rd_progress *progress, void *user) {
    (void)progress;
    ++*(unsigned long *)user;
}

/* The platens' strain rate [1/s]; 0 keeps the kernel's default. */
static double strain_rate = 0.0;

static int loading_options(rd_loading_options *loading) {
    if (failed(rd_loading_options_default(loading), "rd_loading_options_default")) {
        return 1;
    }
    if (strain_rate > 0.0) {
        loading->strain_rate = strain_rate;
    }
    return 0;
}

static int biaxial(const rd_specimen *specimen) {
    const double confining[3] = {0.5e6, 1e6, 2e6};
    double peaks[3];
    unsigned long points = 0;
    rd_loading_options loading;
    rd_triaxial_result result;
    result.struct_size = sizeof result;
    if (loading_options(&loading)) {
        return 1;
    }
    loading.progress = count_point;
    loading.progress_user = &points;
    if (failed(rd_test_triaxial(specimen, confining, 3, &loading, peaks, &result), "rd_test_triaxial")) {
        return 1;
    }
    printf("peak_0 %.17g\npeak_1 %.17g\npeak_2 %.17g\n", peaks[0], peaks[1], peaks[2]);
    printf("friction_angle_rad %.17g\ncohesion %.17g\n", result.friction_angle_rad, result.cohesion);
    printf("progress_points %lu\n", points);
    return 0;
}

static int brazilian(const rd_micro *micro) {
    rd_specimen *disc = NULL;
    rd_loading_options loading;
    rd_brazilian_result result;
    int status = 1;
    result.struct_size = sizeof result;
    if (!failed(rd_specimen_generate_disc(micro, 2, 1, &disc), "rd_specimen_generate_disc") &&
        !loading_options(&loading) &&
        !failed(rd_test_brazilian(disc, &loading, &result), "rd_test_brazilian")) {
        printf("tensile_strength %.17g\n", result.tensile_strength);
        status = 0;
    }
    rd_specimen_free(disc);
    return status;
}

/* Where a platen with inward normal +y (sign 1) or -y (sign -1) touches the outermost ball. */
static double platen_height(const double *x, const double *r, size_t n, double sign) {
    double reach = INFINITY;
    size_t i;
    for (i = 0; i < n; ++i) {
        reach = fmin(reach, sign * x[2 * i + 1] - r[i]);
    }
    return sign * reach;
}

static int host_compression(const rd_specimen *specimen) {
    rd_world *world = NULL;
    rd_linear_params platen;
    rd_bond_state *bonds = NULL;
    rd_bond_break *breaks = NULL;
    double *x = NULL, *r = NULL, force[2];
    double origin[2] = {0.0, 0.0}, up[2] = {0.0, 1.0}, down[2] = {0.0, -1.0};
    double closing[2] = {0.0, 0.1}, opening[2] = {0.0, -0.1}, time = 0.0;
    size_t n = 0, bottom, top, nbonds = 0, nbreaks = 0, i, valid = 0;
    int status = 1;

    if (failed(rd_specimen_world(specimen, &world), "rd_specimen_world") ||
        failed(rd_world_ball_count(world, &n), "rd_world_ball_count")) {
        goto done;
    }
    x = (double *)malloc(2 * n * sizeof *x);
    r = (double *)malloc(n * sizeof *r);
    if (failed(rd_world_get_positions(world, x, 2 * n), "rd_world_get_positions") ||
        failed(rd_world_get_radii(world, r, n), "rd_world_get_radii") ||
        failed(rd_world_bond_count(world, &nbonds), "rd_world_bond_count")) {
        goto done;
    }
    bonds = (rd_bond_state *)malloc(nbonds * sizeof *bonds);
    if (failed(rd_world_get_bonds(world, bonds, nbonds, &nbonds), "rd_world_get_bonds")) {
        goto done;
    }
    printf("bonds %lu\n", (unsigned long)nbonds);

    /* Frictionless platens at the ends, closing at 0.1 m/s each: fast enough to break bonds in a few
     * thousand steps. */
    if (failed(rd_linear_params_default(&platen), "rd_linear_params_default")) {
        goto done;
    }
    platen.modulus = 1.2e9;
    platen.friction = 0.0;
    origin[1] = platen_height(x, r, n, 1.0);
    if (failed(rd_world_add_wall(world, origin, up, 2, &platen, &bottom), "rd_world_add_wall")) {
        goto done;
    }
    origin[1] = platen_height(x, r, n, -1.0);
    if (failed(rd_world_add_wall(world, origin, down, 2, &platen, &top), "rd_world_add_wall") ||
        failed(rd_world_set_wall_velocity(world, bottom, closing, 2), "rd_world_set_wall_velocity") ||
        failed(rd_world_set_wall_velocity(world, top, opening, 2), "rd_world_set_wall_velocity") ||
        failed(rd_world_cycle(world, 3000), "rd_world_cycle") ||
        failed(rd_world_get_wall_force(world, top, force, 2), "rd_world_get_wall_force") ||
        failed(rd_world_time(world, &time), "rd_world_time") ||
        failed(rd_world_break_count(world, &nbreaks), "rd_world_break_count")) {
        goto done;
    }
    breaks = (rd_bond_break *)malloc((nbreaks + 1) * sizeof *breaks);
    if (failed(rd_world_get_breaks(world, 0, breaks, nbreaks, &nbreaks), "rd_world_get_breaks")) {
        goto done;
    }
    for (i = 0; i < nbreaks; ++i) {
        const rd_bond_break *b = &breaks[i];
        valid += b->time > 0.0 && b->time <= time && b->position[2] == 0.0 &&
                 (b->mode == RD_BREAK_TENSION || b->mode == RD_BREAK_SHEAR);
    }
    /* The balls push the top platen up (+y). */
    printf("platen_force %.17g\nhost_breaks %lu\nvalid_breaks %lu\n", force[1], (unsigned long)nbreaks,
           (unsigned long)valid);
    status = 0;
done:
    free(breaks);
    free(bonds);
    free(r);
    free(x);
    rd_world_free(world);
    return status;
}

int main(int argc, char **argv) {
    rd_micro *micro = NULL;
    rd_specimen *specimen = NULL;
    int status = 1;
    if (argc < 2) {
        fprintf(stderr, "usage: %s MICRO.toml [STRAIN_RATE]\n", argv[0]);
        return 2;
    }
    if (argc > 2) {
        strain_rate = strtod(argv[2], NULL);
    }
    if (!failed(rd_micro_load(argv[1], &micro), "rd_micro_load") &&
        !failed(rd_specimen_generate(micro, 2, 1, &specimen), "rd_specimen_generate")) {
        status = biaxial(specimen) || brazilian(micro) || host_compression(specimen);
    }
    rd_specimen_free(specimen);
    rd_micro_free(micro);
    return status;
}
