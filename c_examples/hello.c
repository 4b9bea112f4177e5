/* Two equal disks collide head-on through a damped linear contact; prints the coefficient of restitution,
 * which for a linear spring-dashpot is exp(-pi zeta / sqrt(1 - zeta^2)) at damping ratio zeta. */
#include <stdio.h>
#include <stdlib.h>

#include "rockdem.h"

static void check(rd_status status, const char *what) {
    char message[512];
    if (status == RD_OK) {
        return;
    }
    rd_last_error_message(message, sizeof message);
    fprintf(stderr, "%s failed (status %d): %s\n", what, (int)status, message);
    exit(1);
}

int main(void) {
    const double radius = 0.01, density = 2650.0, speed = 0.5, gap = 1e-4, zeta = 0.2;
    const double positions[4] = {-(radius + gap), 0.0, radius + gap, 0.0};
    const double radii[2] = {radius, radius};
    const double densities[2] = {density, density};
    const double velocities[4] = {speed, 0.0, -speed, 0.0};
    double after[4];
    uint64_t ids[2];
    rd_linear_params contact;
    rd_world *world = NULL;

    check(rd_world_new(2, 1, &world), "rd_world_new");
    check(rd_linear_params_default(&contact), "rd_linear_params_default");
    contact.modulus = 1e8;
    contact.friction = 0.0;
    contact.normal_damping = zeta;
    check(rd_world_set_linear(world, &contact), "rd_world_set_linear");
    /* Far below the critical timestep (about 6e-5 s here), so the contact is resolved in ~2000 steps. */
    check(rd_world_set_fixed_timestep(world, 1e-7), "rd_world_set_fixed_timestep");
    check(rd_world_add_balls(world, 2, positions, 4, radii, densities, ids), "rd_world_add_balls");
    check(rd_world_set_velocities(world, velocities, 4), "rd_world_set_velocities");

    /* The gap closes after 2e-4 s and the contact lasts about 2e-4 s; the balls then fly apart freely. */
    check(rd_world_cycle_until(world, 1e-3), "rd_world_cycle_until");
    check(rd_world_get_velocities(world, after, 4), "rd_world_get_velocities");
    printf("zeta %.17g\n", zeta);
    printf("restitution %.17g\n", (after[2] - after[0]) / (2.0 * speed));
    rd_world_free(world);
    return 0;
}
