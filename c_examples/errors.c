/* Every kind of bad call gets the right status and a message that names what is wrong, changes nothing, and
 * crashes nothing. Exits 0 when every check holds. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rockdem.h"

static int checks = 0, failures = 0;

/* The status must be `want` and the thread's last error message must contain `needle`. */
static void expect(rd_status got, rd_status want, const char *needle, const char *what) {
    char message[512];
    rd_last_error_message(message, sizeof message);
    ++checks;
    if (got != want) {
        fprintf(stderr, "FAIL %s: status %d, expected %d (%s)\n", what, (int)got, (int)want, message);
        ++failures;
    } else if (needle != NULL && strstr(message, needle) == NULL) {
        fprintf(stderr, "FAIL %s: message '%s' does not mention '%s'\n", what, message, needle);
        ++failures;
    } else {
        printf("ok   %-44s %d  %s\n", what, (int)got, want == RD_OK ? "" : message);
    }
}

static void expect_true(int condition, const char *what) {
    ++checks;
    if (!condition) {
        fprintf(stderr, "FAIL %s\n", what);
        ++failures;
    }
}

static void version(void) {
    uint32_t major = 99, minor = 99, patch = 99, abi = 99;
    expect(rd_version(&major, &minor, &patch, &abi), RD_OK, NULL, "rd_version");
    expect_true(major == RD_VERSION_MAJOR && minor == RD_VERSION_MINOR && patch == RD_VERSION_PATCH &&
                    abi == RD_ABI_VERSION,
                "the library's version is the header's");
    expect(rd_version(NULL, &minor, &patch, &abi), RD_NULL_ARGUMENT, "major is NULL", "rd_version(NULL)");
}

static void handles(void) {
    rd_world *world = (rd_world *)&checks; /* must be reset to NULL on failure */
    rd_micro *micro = NULL;
    expect(rd_world_new(4, 1, &world), RD_INVALID_ARGUMENT, "dim", "rd_world_new(dim 4)");
    expect_true(world == NULL, "a failed rd_world_new hands back NULL");
    expect(rd_world_new(2, 1, NULL), RD_NULL_ARGUMENT, "out is NULL", "rd_world_new(out NULL)");
    expect(rd_world_cycle(NULL, 1), RD_NULL_ARGUMENT, "world is NULL", "rd_world_cycle(NULL)");
    expect(rd_micro_load("/nonexistent/micro.toml", &micro), RD_IO, "/nonexistent/micro.toml",
           "rd_micro_load(missing file)");
    expect_true(micro == NULL, "a failed rd_micro_load hands back NULL");
    expect(rd_micro_load(NULL, &micro), RD_NULL_ARGUMENT, "path is NULL", "rd_micro_load(NULL)");
    expect(rd_micro_parse("[micro]\nE_C = 1\n[specimen]\n", &micro), RD_INVALID_ARGUMENT, "E_C",
           "rd_micro_parse(misspelt key)");
    expect(rd_test_uniaxial(NULL, NULL, NULL), RD_NULL_ARGUMENT, "specimen is NULL",
           "rd_test_uniaxial(NULL)");
    rd_world_free(NULL);
    rd_micro_free(NULL);
    rd_specimen_free(NULL);
}

static size_t ball_count(const rd_world *world) {
    size_t n = 0;
    expect(rd_world_ball_count(world, &n), RD_OK, NULL, "rd_world_ball_count");
    return n;
}

static void balls(rd_world *world) {
    /* Two disks overlapping by 1 mm, so that they touch after a step. */
    double positions[4] = {-0.0095, 0.0, 0.0095, 0.0};
    double radii[2] = {0.01, 0.01}, densities[2] = {2650.0, 2650.0};
    double bad_radii[2] = {0.01, NAN};
    double buffer[6], before[4], bad_velocities[4] = {0.0, 0.0, INFINITY, 0.0};
    double gravity[3] = {0.0, -9.81, 0.0};
    uint64_t ids[2];

    expect(rd_world_add_balls(world, 2, positions, 4, radii, densities, ids), RD_OK, NULL,
           "rd_world_add_balls");
    expect(rd_world_add_balls(world, 2, positions, 4, bad_radii, densities, ids), RD_INVALID_ARGUMENT,
           "balls[1]: invalid ball.radius", "rd_world_add_balls(NaN radius)");
    expect_true(ball_count(world) == 2, "a refused rd_world_add_balls adds no ball");
    expect(rd_world_write_vtk(world, NULL), RD_NULL_ARGUMENT, "path is NULL",
           "rd_world_write_vtk(NULL)");
    expect(rd_world_write_vtk(world, "/nonexistent/frame.vtu"), RD_IO, "/nonexistent/frame.vtu",
           "rd_world_write_vtk(unwritable)");
    expect(rd_world_add_balls(world, 1, positions, 2, NULL, densities, ids), RD_NULL_ARGUMENT,
           "radii is NULL", "rd_world_add_balls(radii NULL)");
    expect(rd_world_add_balls(world, 2, positions, 6, radii, densities, ids), RD_INVALID_ARGUMENT,
           "exactly 4", "rd_world_add_balls(3D positions)");

    expect(rd_world_get_positions(world, NULL, 4), RD_NULL_ARGUMENT, "positions is NULL",
           "rd_world_get_positions(NULL buffer)");
    expect(rd_world_get_positions(world, buffer, 3), RD_BUFFER_TOO_SMALL, "4 are needed",
           "rd_world_get_positions(short buffer)");
    expect(rd_world_get_positions(world, buffer, 6), RD_INVALID_ARGUMENT, "exactly 4",
           "rd_world_get_positions(3D buffer)");
    expect(rd_world_remove_ball(world, 999), RD_NOT_FOUND, "unknown ball id 999",
           "rd_world_remove_ball(unknown id)");
    expect(rd_world_set_fixity(world, 12345, true, false), RD_NOT_FOUND, "12345",
           "rd_world_set_fixity(unknown id)");

    expect(rd_world_get_velocities(world, before, 4), RD_OK, NULL, "rd_world_get_velocities");
    expect(rd_world_set_velocities(world, bad_velocities, 4), RD_INVALID_ARGUMENT, "velocities[2]",
           "rd_world_set_velocities(infinite)");
    expect(rd_world_get_velocities(world, buffer, 4), RD_OK, NULL, "rd_world_get_velocities");
    expect_true(memcmp(before, buffer, sizeof before) == 0, "a refused set changes no velocity");
    expect(rd_world_set_gravity(world, gravity, 3), RD_INVALID_ARGUMENT, "gravity",
           "rd_world_set_gravity(3 components in 2D)");
}

static void settings(rd_world *world) {
    rd_linear_params linear;
    rd_bond_params bond;
    expect(rd_linear_params_default(&linear), RD_OK, NULL, "rd_linear_params_default");
    linear.struct_size = 8;
    expect(rd_world_set_linear(world, &linear), RD_INVALID_ARGUMENT, "struct_size",
           "rd_world_set_linear(unknown struct_size)");
    {
        /* A struct from an older, smaller header: only its size is read before it is refused. */
        uint32_t *older = (uint32_t *)malloc(2 * sizeof *older);
        older[0] = 2 * sizeof *older;
        older[1] = 0;
        expect(rd_world_set_linear(world, (const rd_linear_params *)older), RD_INVALID_ARGUMENT, "struct_size",
               "rd_world_set_linear(an 8-byte struct)");
        free(older);
    }
    expect(rd_linear_params_default(&linear), RD_OK, NULL, "rd_linear_params_default");
    linear.modulus = -1.0;
    expect(rd_world_set_linear(world, &linear), RD_INVALID_ARGUMENT, "modulus",
           "rd_world_set_linear(negative modulus)");
    expect(rd_world_set_linear(world, NULL), RD_NULL_ARGUMENT, "params is NULL",
           "rd_world_set_linear(NULL)");
    expect(rd_bond_params_default(&bond), RD_OK, NULL, "rd_bond_params_default");
    bond.friction_angle_rad = 2.0;
    expect(rd_world_set_parallel_bond(world, &bond, 1), RD_INVALID_ARGUMENT, "friction_angle",
           "rd_world_set_parallel_bond(phi > 90 deg)");
    expect(rd_world_add_bond(world, 0, 1), RD_INVALID_ARGUMENT, "bond.params",
           "rd_world_add_bond(before the parameters)");
    expect(rd_world_set_damping(world, 1.5), RD_INVALID_ARGUMENT, "local_damping",
           "rd_world_set_damping(1.5)");
    expect(rd_world_set_fixed_timestep(world, NAN), RD_INVALID_ARGUMENT, "fixed_dt",
           "rd_world_set_fixed_timestep(NaN)");
    expect(rd_world_remove_wall(world, 3), RD_NOT_FOUND, "unknown wall id 3",
           "rd_world_remove_wall(unknown index)");
    expect(rd_world_set_wall_servo(world, 0, 1e6, 1.0, 0.1), RD_NOT_FOUND, "wall",
           "rd_world_set_wall_servo(unknown index)");
}

static void joints(rd_world *world) {
    rd_joint_params joint;
    rd_joint_contact contacts[1];
    double centre[2] = {0.0, 0.0}, above[2] = {0.0, 1.0}, centre_3d[3] = {0.0, 0.0, 0.0};
    size_t index = 99, count = 99;
    expect(rd_world_add_joint(world, centre, 2, 0.0, 0.0, 0.0, &index), RD_INVALID_ARGUMENT, "joint.params",
           "rd_world_add_joint(before the parameters)");
    expect(rd_joint_params_default(&joint), RD_OK, NULL, "rd_joint_params_default");
    joint.struct_size = 8;
    expect(rd_world_set_smooth_joint(world, &joint), RD_INVALID_ARGUMENT, "struct_size",
           "rd_world_set_smooth_joint(unknown struct_size)");
    expect(rd_joint_params_default(&joint), RD_OK, NULL, "rd_joint_params_default");
    joint.update = 7;
    expect(rd_world_set_smooth_joint(world, &joint), RD_INVALID_ARGUMENT, "joint.update",
           "rd_world_set_smooth_joint(update 7)");
    joint.update = RD_CLOSURE_EXACT;
    joint.dilation_rad = 2.0;
    expect(rd_world_set_smooth_joint(world, &joint), RD_INVALID_ARGUMENT, "joint.dilation",
           "rd_world_set_smooth_joint(psi > 90 deg)");
    joint.dilation_rad = 0.0;
    expect(rd_world_set_smooth_joint(world, &joint), RD_OK, NULL, "rd_world_set_smooth_joint");
    expect(rd_world_set_joint_rule(world, 5), RD_INVALID_ARGUMENT, "joint.rule", "rd_world_set_joint_rule(5)");
    expect(rd_world_add_joint(world, centre, 2, 0.0, 0.0, 0.0, NULL), RD_NULL_ARGUMENT, "index_out is NULL",
           "rd_world_add_joint(index_out NULL)");
    expect(rd_world_add_joint(world, centre_3d, 3, 0.0, 0.0, 0.0, &index), RD_INVALID_ARGUMENT, "exactly 2",
           "rd_world_add_joint(3D point)");
    expect(rd_world_add_joint(world, centre, 2, 2.0, 0.0, 0.0, &index), RD_INVALID_ARGUMENT, "joint.dip",
           "rd_world_add_joint(dip > 90 deg)");
    expect(rd_world_add_joint(world, centre, 2, 0.0, 0.0, NAN, &index), RD_INVALID_ARGUMENT, "joint.extent",
           "rd_world_add_joint(NaN extent)");
    expect(rd_world_add_joint(world, above, 2, 0.0, 0.0, 0.0, &index), RD_INVALID_ARGUMENT, "misses",
           "rd_world_add_joint(above every ball)");
    expect_true(index == 99, "a refused rd_world_add_joint hands back no index");
    expect(rd_world_joint_contact_count(world, &count), RD_OK, NULL, "rd_world_joint_contact_count");
    expect_true(count == 0, "a refused joint takes no contact");
    expect(rd_world_get_joint_contacts(world, contacts, 1, NULL), RD_NULL_ARGUMENT, "count is NULL",
           "rd_world_get_joint_contacts(count NULL)");
}

#ifdef __cplusplus
static const char *specimen_path = "/tmp/rockdem-errors-cpp.rds";
#else
static const char *specimen_path = "/tmp/rockdem-errors-c.rds";
#endif

/* A specimen saved and loaded back reports the same genesis; its file is not a world's. */
static void saved_specimen(const rd_specimen *specimen) {
    rd_specimen *copy = NULL;
    rd_world *world = NULL;
    rd_genesis_report made, loaded;
    made.struct_size = sizeof made;
    loaded.struct_size = sizeof loaded;
    expect(rd_specimen_save(specimen, NULL), RD_NULL_ARGUMENT, "path is NULL", "rd_specimen_save(NULL)");
    expect(rd_specimen_save(specimen, specimen_path), RD_OK, NULL, "rd_specimen_save");
    expect(rd_specimen_load(specimen_path, 1, &copy), RD_OK, NULL, "rd_specimen_load");
    expect(rd_specimen_report(specimen, &made), RD_OK, NULL, "rd_specimen_report");
    expect(rd_specimen_report(copy, &loaded), RD_OK, NULL, "rd_specimen_report(loaded)");
    expect_true(made.balls == loaded.balls && made.bonds == loaded.bonds && made.porosity == loaded.porosity,
                "the loaded specimen is the saved one");
    expect(rd_world_load(specimen_path, 1, &world), RD_INVALID_ARGUMENT, "a specimen checkpoint",
           "rd_world_load(a specimen's file)");
    expect_true(world == NULL, "a refused rd_world_load hands back NULL");
    rd_specimen_free(copy);
    remove(specimen_path);
}

/* A few balls are enough: every refusal below comes before any loading. */
static const char *tiny_micro = "[micro]\nD_min = \"1 mm\"\nm_r = 1.5\nE_c = \"1.2 GPa\"\nk_r = 2.5\n"
                                "Ebar_c = \"1.2 GPa\"\nkbar_r = 2.5\nmu = 0.5\n"
                                "tensile_strength_mean = \"5 MPa\"\ntensile_strength_std = \"1 MPa\"\n"
                                "cohesion_mean = \"5 MPa\"\ncohesion_std = \"1 MPa\"\n"
                                "friction_angle = \"0 deg\"\nlambda = 1.0\ndensity = \"2650 kg/m^3\"\n"
                                "local_damping = 0.7\nporosity = 0.16\nseed = 1\n"
                                "[specimen]\nshape = \"rectangle\"\nwidth = \"10 mm\"\nheight = \"5 mm\"\n";

static void joint_tests(void) {
    rd_micro *micro = NULL;
    rd_specimen *specimen = NULL;
    rd_joint_params joint;
    rd_closure_options closure;
    rd_closure_result closure_result;
    rd_shear_options shear;
    rd_shear_result shear_result;
    double twice[2] = {1e6, 1e6};
    closure_result.struct_size = sizeof closure_result;
    shear_result.struct_size = sizeof shear_result;
    expect(rd_joint_params_default(&joint), RD_OK, NULL, "rd_joint_params_default");
    expect(rd_test_direct_shear(NULL, &joint, NULL, &shear_result), RD_NULL_ARGUMENT, "specimen is NULL",
           "rd_test_direct_shear(specimen NULL)");
    expect(rd_test_closure(NULL, &joint, NULL, &closure_result), RD_NULL_ARGUMENT, "specimen is NULL",
           "rd_test_closure(specimen NULL)");
    expect(rd_micro_parse(tiny_micro, &micro), RD_OK, NULL, "rd_micro_parse(tiny specimen)");
    expect(rd_specimen_generate(micro, 2, 1, &specimen), RD_OK, NULL, "rd_specimen_generate(tiny)");
    expect(rd_test_direct_shear(specimen, NULL, NULL, &shear_result), RD_NULL_ARGUMENT, "joint is NULL",
           "rd_test_direct_shear(joint NULL)");
    expect(rd_test_closure(specimen, &joint, NULL, NULL), RD_NULL_ARGUMENT, "out is NULL",
           "rd_test_closure(out NULL)");
    expect(rd_shear_options_default(&shear), RD_OK, NULL, "rd_shear_options_default");
    shear.shear_velocity = -0.1;
    expect(rd_test_direct_shear(specimen, &joint, &shear, &shear_result), RD_INVALID_ARGUMENT, "shear_velocity",
           "rd_test_direct_shear(negative shear velocity)");
    expect(rd_shear_options_default(&shear), RD_OK, NULL, "rd_shear_options_default");
    shear.rule = 7;
    expect(rd_test_direct_shear(specimen, &joint, &shear, &shear_result), RD_INVALID_ARGUMENT, "rule",
           "rd_test_direct_shear(rule 7)");
    expect(rd_shear_options_default(&shear), RD_OK, NULL, "rd_shear_options_default");
    shear.normal_stresses = twice;
    shear.normal_stress_count = 2;
    expect(rd_test_direct_shear(specimen, &joint, &shear, &shear_result), RD_INVALID_ARGUMENT,
           "normal_stresses[1]", "rd_test_direct_shear(a normal stress twice)");
    shear.normal_stresses = NULL;
    expect(rd_test_direct_shear(specimen, &joint, &shear, &shear_result), RD_NULL_ARGUMENT,
           "normal_stresses is NULL", "rd_test_direct_shear(normal_stresses NULL)");
    expect(rd_closure_options_default(&closure), RD_OK, NULL, "rd_closure_options_default");
    closure.fit_from = 1.0;
    expect(rd_test_closure(specimen, &joint, &closure, &closure_result), RD_INVALID_ARGUMENT, "fit_from",
           "rd_test_closure(fit_from 1)");
    joint.ks = 0.0;
    expect(rd_test_closure(specimen, &joint, NULL, &closure_result), RD_INVALID_ARGUMENT, "joint.ks",
           "rd_test_closure(ks 0)");
    saved_specimen(specimen);
    rd_specimen_free(specimen);
    rd_micro_free(micro);
}

static void lists_and_cycle(rd_world *world) {
    rd_contact contact;
    size_t count = 99;
    uint64_t steps_before = 0, steps_after = 0;
    expect(rd_world_cycle(world, 1), RD_OK, NULL, "rd_world_cycle");
    expect(rd_world_get_contacts(world, NULL, 0, &count), RD_BUFFER_TOO_SMALL, "room for 0",
           "rd_world_get_contacts(no room)");
    expect_true(count == 1, "the count is set when the buffer is too small");
    expect(rd_world_get_contacts(world, &contact, 1, NULL), RD_NULL_ARGUMENT, "count is NULL",
           "rd_world_get_contacts(count NULL)");
    expect(rd_world_get_contacts(world, &contact, 1, &count), RD_OK, NULL, "rd_world_get_contacts");
    expect_true(contact.ball_a == 0 && contact.ball_b == 1 && contact.force[0] > 0.0 && contact.force[2] == 0.0,
                "the contact pushes ball 1 away along +x");
    expect(rd_world_get_breaks(world, 0, NULL, 0, &count), RD_OK, NULL, "rd_world_get_breaks(empty log)");
    expect_true(count == 0, "no breaks");
    expect(rd_world_get_breaks(world, 1, NULL, 0, &count), RD_INVALID_ARGUMENT, "first",
           "rd_world_get_breaks(first beyond the log)");

    expect(rd_world_steps(world, &steps_before), RD_OK, NULL, "rd_world_steps");
    expect(rd_world_set_fixed_timestep(world, 1.0), RD_OK, NULL, "rd_world_set_fixed_timestep(1 s)");
    expect(rd_world_cycle(world, 10), RD_UNSTABLE, "exceeds the critical timestep",
           "rd_world_cycle(timestep above critical)");
    expect(rd_world_steps(world, &steps_after), RD_OK, NULL, "rd_world_steps");
    expect_true(steps_before == steps_after, "a failed step is not taken");
    expect(rd_world_cycle_until(world, NAN), RD_INVALID_ARGUMENT, "time", "rd_world_cycle_until(NaN)");
}

/* The C and C++ builds of this program run at the same time. */
#ifdef __cplusplus
static const char *checkpoint_path = "/tmp/rockdem-errors-cpp.rdc";
#else
static const char *checkpoint_path = "/tmp/rockdem-errors-c.rdc";
#endif

/* A saved and reloaded world steps on exactly as the one it was saved from. */
static void checkpoints(void) {
    double positions[4] = {-0.0095, 0.0, 0.0095, 0.0};
    double radii[2] = {0.01, 0.01}, densities[2] = {2650.0, 2650.0};
    double kept[4], reloaded[4];
    uint64_t ids[2];
    uint32_t dim = 0;
    rd_world *world = NULL, *copy = (rd_world *)&checks; /* must be reset to NULL on failure */
    FILE *stranger;
    expect(rd_world_new(2, 1, &world), RD_OK, NULL, "rd_world_new");
    expect(rd_world_add_balls(world, 2, positions, 4, radii, densities, ids), RD_OK, NULL, "rd_world_add_balls");
    expect(rd_world_cycle(world, 5), RD_OK, NULL, "rd_world_cycle");
    expect(rd_world_save(world, NULL), RD_NULL_ARGUMENT, "path is NULL", "rd_world_save(NULL)");
    expect(rd_world_save(world, "/nonexistent/world.rdc"), RD_IO, "/nonexistent/world.rdc",
           "rd_world_save(unwritable)");
    expect(rd_world_load("/nonexistent/world.rdc", 1, &copy), RD_IO, "/nonexistent/world.rdc",
           "rd_world_load(missing file)");
    expect_true(copy == NULL, "a failed rd_world_load hands back NULL");
    stranger = fopen(checkpoint_path, "w");
    fputs("not a checkpoint\n", stranger);
    fclose(stranger);
    expect(rd_world_load(checkpoint_path, 1, &copy), RD_INVALID_ARGUMENT, "checkpoint",
           "rd_world_load(not a checkpoint)");
    expect(rd_world_save(world, checkpoint_path), RD_OK, NULL, "rd_world_save");
    expect(rd_world_load(checkpoint_path, 2, &copy), RD_OK, NULL, "rd_world_load");
    expect(rd_world_dim(copy, &dim), RD_OK, NULL, "rd_world_dim");
    expect_true(dim == 2, "the loaded world is 2D");
    expect(rd_world_cycle(world, 50), RD_OK, NULL, "rd_world_cycle");
    expect(rd_world_cycle(copy, 50), RD_OK, NULL, "rd_world_cycle(loaded)");
    expect(rd_world_get_positions(world, kept, 4), RD_OK, NULL, "rd_world_get_positions");
    expect(rd_world_get_positions(copy, reloaded, 4), RD_OK, NULL, "rd_world_get_positions(loaded)");
    expect_true(memcmp(kept, reloaded, sizeof kept) == 0, "the loaded world steps on bit for bit");
    expect_true(kept[2] > positions[2], "the balls moved apart meanwhile");
    rd_world_free(copy);
    rd_world_free(world);
    remove(checkpoint_path);
}

static void messages(void) {
    char small[8];
    size_t need;
    expect(rd_world_cycle(NULL, 1), RD_NULL_ARGUMENT, "world is NULL", "rd_world_cycle(NULL)");
    need = rd_last_error_message(NULL, 0);
    expect_true(need == strlen("world is NULL") + 1, "the needed length counts the NUL");
    expect_true(rd_last_error_message(small, sizeof small) == need, "a short buffer still gets the length");
    expect_true(strcmp(small, "world i") == 0, "a short buffer gets a truncated, terminated copy");
}

int main(void) {
    rd_world *world = NULL;
    version();
    handles();
    expect(rd_world_new(2, 1, &world), RD_OK, NULL, "rd_world_new");
    balls(world);
    settings(world);
    joints(world);
    lists_and_cycle(world);
    rd_world_free(world);
    joint_tests();
    checkpoints();
    messages();
    printf("%d checks, %d failed\n", checks, failures);
    return failures == 0 ? 0 : 1;
}
