/* check.c: replays quadsim's own run through the exported controller and prints the largest difference
 * between the commands it makes and the commands quadsim made.
 *
 * @ORIGIN@
 *
 * Build and run (from this folder):
 *   cc -std=c99 -O2 -ffp-contract=off -o check check.c quadsim_controller.c -lm && ./check replay.csv
 * `./check replay.csv TOLERANCE` exits with status 1 when the largest difference exceeds TOLERANCE
 * (default 1e-9).
 *
 * replay.csv has one header line, then one row per control step (the first row, event 0, is the
 * measurement the controller starts on): the measurement, the reference, quadsim's command u1..u4, and
 * what acted over the period that step began (applied u1..u4, clamped). Every number is written so that it
 * reads back to the same double.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "quadsim_controller.h"

enum { COLUMNS = @COLUMN_COUNT@ };

/* Reads one row of COLUMNS numbers; 0 at the end of the file, -1 on a malformed row. */
static int read_row(FILE *f, double v[COLUMNS]) {
    static char line[16384];
    if (!fgets(line, sizeof line, f)) return 0;
    char *p = line;
    for (int i = 0; i < COLUMNS; i++) {
        char *end;
        v[i] = strtod(p, &end);
        if (end == p) return -1;
        p = end;
        if (i + 1 < COLUMNS) {
            if (*p != ',') return -1;
            p++;
        }
    }
    return 1;
}

static void measurement_of(const double *v, qs_measurement *m) {
    for (int i = 0; i < 3; i++) {
        m->position[i] = v[2 + i];
        m->velocity[i] = v[5 + i];
        m->attitude[i] = v[8 + i];
        m->body_rate[i] = v[11 + i];
        m->reset_position[i] = v[15 + i];
        m->reset_velocity[i] = v[18 + i];
    }
    m->reset_count = (unsigned long)v[14];
}

static void reference_of(const double *v, qs_reference *r) {
    for (int i = 0; i < 3; i++) {
        r->position[i] = v[21 + i];
        r->velocity[i] = v[24 + i];
        r->acceleration[i] = v[27 + i];
    }
    r->yaw = v[30];
    r->yaw_rate = v[31];
    r->yaw_acceleration = v[32];
    r->has_tilt = v[33] != 0.0;
    r->tilt[0] = v[34];
    r->tilt[1] = v[35];
}

int main(int argc, char **argv) {
    if (argc < 2) {
        fprintf(stderr, "usage: %s replay.csv [tolerance]\n", argv[0]);
        return 2;
    }
    double tolerance = argc > 2 ? strtod(argv[2], NULL) : 1e-9;
    FILE *f = fopen(argv[1], "r");
    if (!f) {
        perror(argv[1]);
        return 2;
    }
    char header[16384];
    if (!fgets(header, sizeof header, f)) {
        fprintf(stderr, "%s: empty\n", argv[1]);
        return 2;
    }
    static qs_controller c;
    qs_measurement m;
    qs_reference r;
    qs_actuation applied = {{0.0, 0.0, 0.0, 0.0}, 0};
    qs_command out;
    double v[COLUMNS], largest[4] = {0.0, 0.0, 0.0, 0.0}, overall = 0.0, worst_time = 0.0;
    long rows = 0, line = 1;
    int status;
    while ((status = read_row(f, v)) != 0) {
        line++;
        if (status < 0) {
            fprintf(stderr, "%s:%ld: not %d numbers\n", argv[1], line, COLUMNS);
            return 2;
        }
        measurement_of(v, &m);
        if (v[0] == 0.0) {
            qs_init(&c, &m);
            continue;
        }
        reference_of(v, &r);
        qs_step(&c, &m, &r, &applied, &out);
        for (int i = 0; i < 4; i++) {
            double d = fabs(out.u[i] - v[36 + i]);
            if (!(d <= largest[i])) largest[i] = d; /* a NaN counts as the largest */
            if (!(d <= overall)) {
                overall = d;
                worst_time = v[1];
            }
        }
        for (int i = 0; i < 4; i++) applied.u[i] = v[40 + i];
        applied.clamped = v[44] != 0.0;
        rows++;
    }
    fclose(f);
    printf("%s: %ld control steps of %s replayed\n", argv[1], rows, QS_KIND);
    printf("largest difference: %.3e (u1 %.3e N, u2 %.3e, u3 %.3e, u4 %.3e N m), at t = %.4f s\n", overall,
           largest[0], largest[1], largest[2], largest[3], worst_time);
    if (!(overall <= tolerance)) {
        printf("above the tolerance %.3e\n", tolerance);
        return 1;
    }
    return 0;
}
