/* Why tonemap/kernels.rs runs a power law as two loops: cycles per 8 values of
 * tonemeter's f32 log2 and exp2 (tonemap/fastmath.rs, same constants, Horner form as
 * before the Estrin change) alone, fused into one loop, and as two loops over a 64-value
 * scratch array, on data in L1.
 *
 *   gcc -O3 -mavx2 -mno-fma -fno-trapping-math scripts/pow_chain.c -o /tmp/pow_chain
 *   /tmp/pow_chain 2.9     # the CPU's clock in GHz, for the cycle column
 *
 * On a 2-core AMD EPYC (Zen 1): log2 20, exp2 24, fused 66, two loops 45 cycles.
 * On a 2-core AMD EPYC (Zen 3): log2 0.46, exp2 0.62, fused 1.42, two loops 1.04 ns a value.
 * -fno-trapping-math lets gcc vectorise the compare-selects; without it the loops are
 * scalar. Not part of the build or the tests. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define N 4096
#define REPS 20000
static float X[N], Y[N], T[64];

static inline float from_bits(uint32_t u) { float f; memcpy(&f, &u, 4); return f; }
static inline uint32_t to_bits(float f) { uint32_t u; memcpy(&u, &f, 4); return u; }

static inline float log2_f32(float x) {
    x = x > 1.17549435e-38f ? x : 1.17549435e-38f;
    uint32_t u = to_bits(x) - 0x3f3504f3u;
    int32_t e = ((int32_t)u) >> 23;
    float m = from_bits((u & 0x7fffff) + 0x3f3504f3u);
    float s = (m - 1.f) / (m + 1.f), s2 = s * s;
    float q = (0.5957596f * s2 + 0.9615889f) * s2 + 2.8853904f;
    return (float)e + s * q;
}

static inline float exp2_f32(float y) {
    y = y > -126.f ? y : -126.f;
    y = y < 126.f ? y : 126.f;
    float z = y + 12582912.f, f = y - (z - 12582912.f);
    float p = 0.0013390863f;
    p = p * f + 0.009676032f; p = p * f + 0.05550357f; p = p * f + 0.24022107f;
    p = p * f + 0.6931472f; p = p * f + 1.0000001f;
    return from_bits((to_bits(z) + 127u) << 23) * p;
}

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + t.tv_nsec * 1e-9;
}

static void report(const char *name, double seconds, double ghz) {
    double ns = seconds / ((double)REPS * N) * 1e9;
    printf("%-10s %.3f ns a value, %.1f cycles per 8 values\n", name, ns, ns * ghz * 8);
}

#define TIME(name, body)                                                             \
    do {                                                                             \
        double t0 = now();                                                           \
        for (int r = 0; r < REPS; r++) {                                             \
            body;                                                                    \
            __asm__ volatile("" ::"r"(Y), "r"(T) : "memory");                        \
        }                                                                            \
        report(name, now() - t0, ghz);                                               \
    } while (0)

int main(int argc, char **argv) {
    double ghz = argc > 1 ? atof(argv[1]) : 2.9;
    for (int i = 0; i < N; i++) X[i] = 0.01f + i * 0.37f;
    TIME("log2", for (int i = 0; i < N; i++) Y[i] = log2_f32(X[i]));
    TIME("exp2", for (int i = 0; i < N; i++) Y[i] = exp2_f32(X[i] * 0.001f));
    TIME("fused", for (int i = 0; i < N; i++) Y[i] = exp2_f32(0.6f * log2_f32(X[i]) - 3.f));
    TIME("two loops", for (int b = 0; b < N; b += 64) {
        for (int i = 0; i < 64; i++) T[i] = 0.6f * log2_f32(X[b + i]) - 3.f;
        for (int i = 0; i < 64; i++) Y[b + i] = exp2_f32(T[i]);
    });
    return 0;
}
