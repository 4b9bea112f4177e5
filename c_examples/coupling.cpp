// A host loop as a coupled continuum or fluid code runs it (C++17): every step it computes its own force on
// each ball from the state it reads back, hands the forces over in one bulk call, advances one step, and reads
// the positions back in one call. The field here is uniform per ball, so the result has a closed form:
// after N steps of dt the kernel's integrator (v += F/m dt, then x += v dt) gives
// x = x0 + F/m dt^2 N(N+1)/2, which is F t^2 / (2m) up to a factor 1 + 1/N.
#include <cmath>
#include <cstdio>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "rockdem.h"

namespace {

void check(rd_status status, const char *what) {
    if (status == RD_OK) {
        return;
    }
    std::string message(rd_last_error_message(nullptr, 0), '\0');
    rd_last_error_message(message.data(), message.size());
    throw std::runtime_error(std::string(what) + ": " + message.c_str());
}

using World = std::unique_ptr<rd_world, decltype(&rd_world_free)>;

World make_world(uint32_t dim) {
    rd_world *raw = nullptr;
    check(rd_world_new(dim, 1, &raw), "rd_world_new");
    return World(raw, &rd_world_free);
}

constexpr std::size_t dim = 3;

// The host's force on ball i [N]: different for every ball, so a mix-up of balls would show.
std::vector<double> field(std::size_t i) {
    const double f = 0.01 * static_cast<double>(i + 1);
    return {f, -0.5 * f, 0.25 * f};
}

} // namespace

int main(int argc, char **argv) {
    const std::size_t balls = 16;
    const std::size_t steps = argc > 1 ? std::stoul(argv[1]) : 1000;
    const double dt = 1e-3;
    try {
        World world = make_world(dim);
        // Balls 1 m apart along x, far from touching, with radii that differ so their masses do.
        std::vector<double> x0(balls * dim, 0.0), radii(balls), densities(balls, 2650.0);
        for (std::size_t i = 0; i < balls; ++i) {
            x0[i * dim] = static_cast<double>(i);
            radii[i] = 0.05 + 0.01 * static_cast<double>(i % 4);
        }
        std::vector<uint64_t> ids(balls);
        check(rd_world_add_balls(world.get(), balls, x0.data(), x0.size(), radii.data(),
                                 densities.data(), ids.data()),
              "rd_world_add_balls");
        check(rd_world_set_fixed_timestep(world.get(), dt), "rd_world_set_fixed_timestep");
        // Each sphere's mass by hand, rho 4/3 pi r^3: the motion is checked against it, and the library's
        // own masses must agree with it.
        std::vector<double> mass(balls), reported(balls), forces(balls * dim), x(balls * dim);
        check(rd_world_get_masses(world.get(), reported.data(), reported.size()),
              "rd_world_get_masses");
        for (std::size_t i = 0; i < balls; ++i) {
            mass[i] = densities[i] * 4.0 / 3.0 * std::acos(-1.0) * radii[i] * radii[i] * radii[i];
            if (std::fabs(reported[i] - mass[i]) > 1e-12 * mass[i]) {
                std::fprintf(stderr, "coupling: ball %zu has mass %.17g, by hand %.17g\n", i,
                             reported[i], mass[i]);
                return 1;
            }
        }

        for (std::size_t step = 0; step < steps; ++step) {
            check(rd_world_get_positions(world.get(), x.data(), x.size()), "rd_world_get_positions");
            for (std::size_t i = 0; i < balls; ++i) {
                const std::vector<double> f = field(i);
                for (std::size_t k = 0; k < dim; ++k) {
                    forces[i * dim + k] = f[k];
                }
            }
            check(rd_world_set_external_forces(world.get(), forces.data(), forces.size()),
                  "rd_world_set_external_forces");
            check(rd_world_cycle(world.get(), 1), "rd_world_cycle");
        }
        check(rd_world_get_positions(world.get(), x.data(), x.size()), "rd_world_get_positions");

        const double n = static_cast<double>(steps);
        double worst = 0.0;
        for (std::size_t i = 0; i < balls; ++i) {
            const std::vector<double> f = field(i);
            for (std::size_t k = 0; k < dim; ++k) {
                const double expected = f[k] / mass[i] * dt * dt * n * (n + 1.0) / 2.0;
                const double moved = x[i * dim + k] - x0[i * dim + k];
                worst = std::fmax(worst, std::fabs(moved - expected) / std::fabs(expected));
            }
        }
        double time = 0.0;
        check(rd_world_time(world.get(), &time), "rd_world_time");
        std::printf("steps %zu\ntime %.17g\nmax_relative_error %.3e\n", steps, time, worst);
        return worst < 1e-6 ? 0 : 1;
    } catch (const std::exception &e) {
        std::fprintf(stderr, "coupling: %s\n", e.what());
        return 1;
    }
}
