/* SPDX-License-Identifier: GPL-2.0-or-later */
/* Turbulence box generation and probing: wall time and peak RSS for the two grids (each in a
 * forked child, so one grid's peak does not hide the other's), the pure-FFT floor (three in-place
 * complex-to-real transforms of the same box) for the ratio, and ns per fly-through probe.
 * A benchmark: it reports, it does not pass or fail on time. Usage: bench_turb [threads] */
#include <fftw3.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "turb/gc_flythrough.h"
#include "turb/gc_turbbox.h"
#include "turb/gc_vk.h"

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double peak_rss_mib(void)
{
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    return (double)ru.ru_maxrss / 1024.0; /* ru_maxrss is in KiB on Linux */
}

static int cmp_double(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Child: generate one box (or, with fft_only, just run the three transforms) and print a line. */
static int run_child(const int n[3], int threads, int fft_only)
{
    gc_box_dims dims = {{n[0], n[1], n[2]}, {5.0, 5.0, 5.0}};
    gc_vk vk;
    gc_vk_init(&vk, 1.0, 762.0);
    gc_turbbox box;
    char err[256];
    if (gc_turbbox_alloc(&box, &dims, err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        return 1;
    }
    double t0 = now_s(), wall_s;
    if (fft_only) {
        fftwf_init_threads();
        fftwf_plan_with_nthreads(threads);
        fftwf_plan plan = fftwf_plan_dft_c2r_3d(n[0], n[1], n[2], (fftwf_complex *)box.u[0], box.u[0], FFTW_ESTIMATE);
        t0 = now_s();
        for (int c = 0; c < 3; c++)
            fftwf_execute_dft_c2r(plan, (fftwf_complex *)box.u[c], box.u[c]);
        wall_s = now_s() - t0;
        fftwf_destroy_plan(plan);
    } else if (gc_turbbox_generate(&box, &vk, 1, threads, NULL, err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        return 1;
    } else {
        wall_s = now_s() - t0;
    }
    printf("%.4f %.1f\n", wall_s, peak_rss_mib());
    if (!fft_only) { /* probing: the frame path's cost, on the generated box */
        gc_flythrough fly;
        gc_flythrough_init(&fly, &box, NULL, 59.6, 31.0);
        const double vel[3] = {205.8, 0.0, 0.0}, eul[3] = {0.02, 0.04, 0.0};
        double pos[3] = {0.0, 0.0, -6400.0}, g[6], sink = 0.0;
        enum { N = 200000 };
        static double ns[N];
        for (int k = 0; k < N; k++) {
            pos[0] += 205.8 * 0.002;
            const double a = now_s();
            gc_flythrough_gusts(&fly, pos, vel, eul, g);
            ns[k] = 1e9 * (now_s() - a);
            sink += g[2];
        }
        qsort(ns, N, sizeof ns[0], cmp_double);
        printf("%.0f %.0f %.0f %g\n", ns[N / 2], ns[N * 99 / 100], ns[N * 999 / 1000], sink);
    }
    gc_turbbox_free(&box);
    return 0;
}

/* Runs run_child in a fresh process and reads its lines. */
static int measure(const int n[3], int threads, int fft_only, double *wall_s, double *rss_mib, double probe_ns[3])
{
    int fd[2];
    if (pipe(fd) != 0)
        return -1;
    fflush(stdout); /* or the child inherits our buffered lines and sends them down the pipe */
    const pid_t pid = fork();
    if (pid == 0) {
        close(fd[0]);
        dup2(fd[1], 1);
        const int rc = run_child(n, threads, fft_only);
        fflush(stdout);
        _exit(rc);
    }
    close(fd[1]);
    FILE *f = fdopen(fd[0], "r");
    double sink;
    int ok = f && fscanf(f, "%lf %lf", wall_s, rss_mib) == 2;
    if (ok && !fft_only)
        ok = fscanf(f, "%lf %lf %lf %lf", &probe_ns[0], &probe_ns[1], &probe_ns[2], &sink) == 4;
    if (f)
        fclose(f);
    int status = 0;
    waitpid(pid, &status, 0);
    return ok && WIFEXITED(status) && WEXITSTATUS(status) == 0 ? 0 : -1;
}

int main(int argc, char **argv)
{
    const int threads = argc > 1 ? atoi(argv[1]) : 2;
    const int grids[2][3] = {{8192, 32, 32}, {4096, 64, 64}};
    printf("gustcue turbulence box: von Karman, 5 m spacing, L = 762 m, float32, %d threads; median of 3 runs\n",
           threads);
    printf("(a benchmark, not a test; the peers' figures follow from bench/peers.sh)\n\n");
    printf("%-14s %10s %10s %10s %12s %14s\n", "grid", "wall_s", "peak_MiB", "fft_s", "x_fft_floor",
           "probe_ns p50/p99/p99.9");
    for (int g = 0; g < 2; g++) {
        double w[3], r[3], fw[3], fr, probe[3] = {0};
        for (int k = 0; k < 3; k++) {
            if (measure(grids[g], threads, 0, &w[k], &r[k], probe) != 0 ||
                measure(grids[g], threads, 1, &fw[k], &fr, probe + 0) != 0) {
                printf("%dx%dx%d: generation failed\n", grids[g][0], grids[g][1], grids[g][2]);
                return 1;
            }
        }
        /* the probe numbers of the last generating run (the fft-only child does not overwrite them) */
        qsort(w, 3, sizeof w[0], cmp_double);
        qsort(r, 3, sizeof r[0], cmp_double);
        qsort(fw, 3, sizeof fw[0], cmp_double);
        char name[32];
        snprintf(name, sizeof name, "%dx%dx%d", grids[g][0], grids[g][1], grids[g][2]);
        printf("%-14s %10.3f %10.1f %10.3f %12.2f %6.0f/%.0f/%.0f\n", name, w[1], r[1], fw[1], w[1] / fw[1], probe[0],
               probe[1], probe[2]);
    }
    return 0;
}
