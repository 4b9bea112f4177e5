/* Uniaxial compression test through the C API: generates the bonded specimen a micro-parameter file
 * describes and prints Young's modulus and the UCS, as `calibrate measure ucs` does.
 * Usage: ucs MICRO.toml [DIM [THREADS]] */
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

int main(int argc, char **argv) {
    rd_micro *micro = NULL;
    rd_specimen *specimen = NULL;
    rd_genesis_report genesis;
    rd_loading_options loading;
    rd_uniaxial_result result;
    unsigned dim = argc > 2 ? (unsigned)atoi(argv[2]) : 2;
    size_t threads = argc > 3 ? (size_t)atoi(argv[3]) : 0;
    int status = 1;

    if (argc < 2) {
        fprintf(stderr, "usage: %s MICRO.toml [DIM [THREADS]]\n", argv[0]);
        return 2;
    }
    genesis.struct_size = sizeof genesis;
    result.struct_size = sizeof result;
    if (failed(rd_micro_load(argv[1], &micro), "rd_micro_load") ||
        failed(rd_specimen_generate(micro, dim, threads, &specimen), "rd_specimen_generate") ||
        failed(rd_specimen_report(specimen, &genesis), "rd_specimen_report") ||
        failed(rd_loading_options_default(&loading), "rd_loading_options_default") ||
        failed(rd_test_uniaxial(specimen, &loading, &result), "rd_test_uniaxial")) {
        goto done;
    }
    printf("balls %llu\nbonds %llu\n", (unsigned long long)genesis.balls,
           (unsigned long long)genesis.bonds);
    printf("E %.17g\n", result.young_modulus);
    printf("UCS %.17g\n", result.ucs);
    status = 0;
done:
    rd_specimen_free(specimen);
    rd_micro_free(micro);
    return status;
}
