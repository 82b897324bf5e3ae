#!/usr/bin/env python3
"""Recompute the tone-mapping test vectors of docs/operators.md from its formulas.

Plain Python (f64, standard library only), written from the formulas in docs/operators.md and
not from tonemeter's code, so it checks the document and the vectors that
tests/it/tonemap_vectors.rs asserts. Prints each row to 5 decimals and exits 1 if any value
differs from the table below by more than 6e-6 (the tests' tolerance).

    python3 scripts/operator_vectors.py
"""
import math
import sys

L = [0.0, 0.01, 0.1, 1.0, 10.0, 50.0, 100.0, 1000.0]
WR, WG, WB = 0.21263901, 0.71516868, 0.07219232


def lum(c):
    return WR * c[0] + WG * c[1] + WB * c[2]


def xyz(c):
    r, g, b = c
    return (0.4124564 * r + 0.3575761 * g + 0.1804375 * b,
            0.2126729 * r + 0.7151522 * g + 0.0721750 * b,
            0.0193339 * r + 0.1191920 * g + 0.9503041 * b)


def scotopic(c):
    x, y, z = xyz(c)
    return 0.0 if x <= 0 else max(0.0, y * (1.33 * (1 + (y + z) / x) - 1.68))


def clip(v):
    return min(max(v, 0.0), 1.0)


def mean(v):
    return sum(v) / len(v)


def log_average(ys):
    ls = [math.log(y) for y in ys if y > 1e-7]
    return math.exp(sum(ls) / len(ls)) if ls else 0.0


def median(v):
    v = sorted(v)
    n = len(v)
    return v[n // 2] if n % 2 else 0.5 * (v[n // 2 - 1] + v[n // 2])


# Display defaults.
LDMAX, CONTRAST = 100.0, 50.0


def channel(f, px, lo=0.0):
    return [[clip(f(max(c, 0.0))) for c in p] for p in px]


def ratio(f, px):
    out = []
    for p in px:
        y = lum(p)
        out.append([0.0] * 3 if y <= 0 else [clip(c * f(y) / y) for c in p])
    return out


def grey(scale=1.0):
    return [[l * scale] * 3 for l in L]


# --- the operators -------------------------------------------------------------------------

def linear_max(px, emitter=None):
    if emitter is None:
        lmax = max(max(p) for p in px)
    else:
        lmax = max(max(p) for p, e in zip(px, emitter) if not e)
    return channel(lambda x: x / lmax, px)


def mean_value(px, hot=None):
    ys = [lum(p) for p in px]
    lave = mean(ys) if hot is None else mean([y for y in ys if 0 < y < hot])
    return channel(lambda x: 0.5 * x / lave, px)


def interactive(px, a=0.0, c=CONTRAST, x=None, affine=False):
    lave = mean([lum(p) for p in px])
    s = 2 ** (1 + a) * lave / (1 + c)
    e = c * s
    cl = lambda v: min(max(v, s), e)
    if x is None:
        f = lambda v: cl(v) / e
    elif not affine:
        f = lambda v: (cl(v) / e) ** x
    else:
        dmin = 1 / CONTRAST
        u = (1 - dmin) / (e ** x - s ** x)
        w = 1 - u * e ** x
        f = lambda v: u * cl(v) ** x + w
    return channel(f, px), s, e


def min_info_loss(px, c=CONTRAST, unit="component"):
    top = max(max(p) for p in px)
    lo = top * 2.0 ** -30
    d = 0.005
    k_bins = round(30 / d) + 1
    bin_of = lambda v: 0 if not v > lo else min(max(math.floor((math.log2(v) - math.log2(lo)) / d + 0.5), 0), k_bins - 1)
    clip_n = max(round(math.log2(c) / d), 1)
    best = None
    if unit == "component":
        h = [0] * k_bins
        for p in px:
            for v in p:
                h[bin_of(max(v, 0.0))] += 1
        total = sum(h)
        inside = sum(h[:clip_n])
        for a in range(0, k_bins - clip_n + 1):
            if a > 0:
                inside += h[a + clip_n - 1] - h[a - 1]
            lost = total - inside
            if best is None or lost < best[1]:
                best = (a, lost)
    else:
        pairs = [(bin_of(max(min(p), 0.0)), bin_of(max(p))) for p in px]
        for a in range(0, k_bins - clip_n + 1):
            kept = sum(1 for klo, khi in pairs if khi - clip_n + 1 <= a <= klo)
            lost = len(px) - kept
            if best is None or lost < best[1]:
                best = (a, lost)
    A = lo * 2 ** (best[0] * d)
    B = c * A
    return channel(lambda v: min(max(v, A), B) / B, px), A, B, best[1]


def incident(px, lux, c_atm=1.0):
    m = math.pi / median(lux)
    return channel(lambda v: c_atm * m * v, px), m


def ward94(px, lwa=None):
    lwa = lwa or log_average([lum(p) for p in px])
    sf = (1 / LDMAX) * ((1.219 + (LDMAX / 2) ** 0.4) / (1.219 + lwa ** 0.4)) ** 2.5
    return channel(lambda v: sf * v, px), sf


def schlick94(px, p=None, M=1.0, N=256.0, mode="ratio"):
    if mode == "channel":
        vals = [v for q in px for v in q]
    else:
        vals = [lum(q) for q in px]
    lmax = max(vals)
    lmin = min(v for v in vals if v > 0)
    if p is None:
        p = max(M * (lmax - lmin) / (lmin * (N - M)), 1.0)
    f = lambda v: p * (v / lmax) / ((p - 1) * (v / lmax) + 1)
    return (ratio(f, px) if mode == "ratio" else channel(f, px)), p


def exponential(px):
    lave = mean([lum(p) for p in px])
    return ratio(lambda y: 1 - math.exp(-y / lave), px)


LAMBERT = math.pi * 1e-4  # lamberts per cd/m²


def tr_alpha(la):
    return 0.4 * math.log10(la * LAMBERT) + 2.92


def tr_beta(la):
    x = math.log10(la * LAMBERT)
    return -0.4 * x * x - 2.584 * x + 2.0208


def tumblin_rushmeier93(px, ldmax=LDMAX, cmax=100.0, lwa=None, cal=False):
    lda = ldmax if cal else ldmax / math.sqrt(cmax)
    if lwa is None:
        lwa = 10 ** 0.84 * log_average([lum(p) for p in px])
    aw, bw, ad, bd = tr_alpha(lwa), tr_beta(lwa), tr_alpha(lda), tr_beta(lda)
    r = aw / ad
    offset = 0.0 if cal else -1 / cmax

    def f(v):
        ld = (v * LAMBERT) ** r * 10 ** ((bw - bd) / ad) / LAMBERT  # cd/m²
        return ld / ldmax + offset
    return channel(f, px), (lwa, lda, aw, bw, ad, bd)


def tr_gamma(l):
    return 2.655 if l > 100 else 1.855 + 0.4 * math.log10(l + 2.3e-5)


def tumblin_rushmeier99(px, lda=20.0, cmax=100.0, ln=False):
    lwa = log_average([lum(p) for p in px])
    gw, gd = tr_gamma(lwa), tr_gamma(lda)
    gwd = gw / (1.855 + 0.4 * (math.log(lda) if ln else math.log10(lda)))
    m = math.sqrt(cmax) ** (gwd - 1)
    return ratio(lambda y: lda * m * (y / lwa) ** (gw / gd) / LDMAX, px)


def log_tp(x):
    if x <= -2.6:
        return -0.72
    if x >= 1.9:
        return x - 1.255
    return (0.249 * x + 0.65) ** 2.7 - 0.72


def log_ts(x):
    if x <= -3.94:
        return -2.86
    if x >= -1.44:
        return x - 0.395
    return (0.405 * x + 1.6) ** 2.18 - 2.86


tp = lambda la: 10 ** log_tp(math.log10(la))
ts = lambda la: 10 ** log_ts(math.log10(la))


def mesopic_k(lwa):
    top, bot = math.log10(5.62), math.log10(5.62e-3)
    return min(max((top - math.log10(lwa)) / (top - bot), 0.0), 1.0)


def ferwerda96(px, ms_ts=False):
    lwa = 0.5 * max(lum(p) for p in px)
    lwas = 0.5 * max(scotopic(p) for p in px)
    lda = LDMAX / 2
    mp = tp(lda) / tp(lwa)
    ms = (ts(lda) if ms_ts else tp(lda)) / ts(lwas)
    k = mesopic_k(lwa)
    out = [[clip((mp * max(c, 0.0) + k * ms * scotopic(p)) / LDMAX) for c in p] for p in px]
    return out, (lwa, lwas, k, mp, ms)


def acuity(la):
    return 17.25 * math.atan(1.4 * math.log10(la) + 0.35) + 25.72


def srgb8(n):
    n = clip(n)
    v = 12.92 * n if n <= 0.0031308 else 1.055 * n ** (1 / 2.4) - 0.055
    return round(255 * v)


# --- the table (docs/operators.md, "Test vectors") --------------------------------------

ROWS = [
    ("linear-max", linear_max(grey()),
     [0, 0.00001, 0.00010, 0.00100, 0.01000, 0.05000, 0.10000, 1]),
    ("linear-max-nonemitting, 1000 is an emitter", linear_max(grey(), [0] * 7 + [1]),
     [0, 0.00010, 0.00100, 0.01000, 0.10000, 0.50000, 1, 1]),
    ("mean-value", mean_value(grey()),
     [0, 0.00003, 0.00034, 0.00344, 0.03445, 0.17225, 0.34450, 1]),
    ("mean-value, hot = 500", mean_value(grey(), hot=500.0),
     [0, 0.00019, 0.00186, 0.01862, 0.18621, 0.93104, 1, 1]),
    ("interactive a=0 c=50", interactive(grey())[0],
     [0.02, 0.02, 0.02, 0.02, 0.03514, 0.17569, 0.35139, 1]),
    ("interactive a=1 c=1000 x=0.4", interactive(grey(), 1.0, 1000.0, 0.4)[0],
     [0.06310, 0.06310, 0.06310, 0.07846, 0.19708, 0.37517, 0.49504, 1]),
    ("interactive a=1 c=1000 x=0.4 affine", interactive(grey(), 1.0, 1000.0, 0.4, True)[0],
     [0.02, 0.02, 0.02, 0.03607, 0.16014, 0.34643, 0.47181, 1]),
    ("min-info-loss c=50", min_info_loss(grey())[0],
     [0.02, 0.02, 0.02, 0.02, 0.09960, 0.49800, 0.99600, 1]),
    ("incident, E = 50..1000 lux", incident(grey(), [50, 100, 200, 400, 1000])[0],
     [0, 0.00016, 0.00157, 0.01571, 0.15708, 0.78540, 1, 1]),
    ("ward94", ward94(grey())[0],
     [0, 0.00053, 0.00532, 0.05321, 0.53211, 1, 1, 1]),
    ("schlick94 auto", schlick94(grey())[0],
     [0, 0.00391, 0.03774, 0.28189, 0.79843, 0.95379, 0.97756, 1]),
    ("exponential", exponential(grey()),
     [0, 0.00007, 0.00069, 0.00687, 0.06658, 0.29142, 0.49792, 0.99898]),
    ("tumblin-rushmeier93", tumblin_rushmeier93(grey())[0],
     [0, 0, 0, 0, 0.02340, 0.18825, 0.41691, 1]),
    ("tumblin-rushmeier93 tumblin.cal",
     tumblin_rushmeier93(grey(), ldmax=0.027 / LAMBERT, lwa=10 ** 0.84 * log_average(L), cal=True)[0],
     [0, 0.00049, 0.00409, 0.03453, 0.29138, 1, 1, 1]),
    ("tumblin-rushmeier99", tumblin_rushmeier99(grey()),
     [0, 0.00064, 0.00502, 0.03935, 0.30821, 1, 1, 1]),
    ("tumblin-rushmeier99 ln", tumblin_rushmeier99(grey(), ln=True),
     [0, 0.00041, 0.00318, 0.02491, 0.19515, 0.82266, 1, 1]),
    ("ferwerda96", ferwerda96(grey())[0],
     [0, 0.00001, 0.00011, 0.00111, 0.01111, 0.05555, 0.11110, 1]),
    ("ferwerda96 x1e-2", ferwerda96(grey(1e-2))[0],
     [0, 0, 0.00004, 0.00042, 0.00416, 0.02081, 0.04163, 0.41627]),
    ("ferwerda96 x1e-4", ferwerda96(grey(1e-4))[0],
     [0, 0, 0.00001, 0.00012, 0.00119, 0.00597, 0.01193, 0.11933]),
    ("ferwerda96 x1e-4 ms=ts", ferwerda96(grey(1e-4), ms_ts=True)[0],
     [0, 0.00001, 0.00007, 0.00070, 0.00698, 0.03490, 0.06981, 0.69808]),
]

TOL = 6e-6


def main():
    bad = 0
    for name, got, want in ROWS:
        g = [p[0] for p in got]
        ok = all(abs(a - b) <= TOL for a, b in zip(g, want))
        bad += not ok
        print("%-45s %s %s" % (name, " ".join("%.5f" % v for v in g), "ok" if ok else "DIFFERS"))
    # Intermediates and the colour / unit cases.
    checks = []
    _, s, e = interactive(grey())
    checks += [("interactive s", s, 5.69173), ("interactive e", e, 284.587)]
    _, A, B, lost = min_info_loss(grey())
    checks += [("min-info-loss A", A, 2.00803), ("min-info-loss B", B, 100.402)]
    checks += [("ward94 sf", ward94(grey())[1], 0.0532111), ("schlick94 p", schlick94(grey())[1], 392.153)]
    _, (lwa, lda, aw, bw, ad, bd) = tumblin_rushmeier93(grey())
    checks += [("tr93 Lwa", lwa, 32.455), ("tr93 alpha_w", aw, 2.12337), ("tr93 beta_w", bw, 5.58048),
               ("tr93 alpha_d", ad, 1.91886), ("tr93 beta_d", bd, 5.98246)]
    for sc, want in [(1e-2, (5.0, 12.865, 0.01692, 4.13671, 0.596038)),
                     (1e-4, (0.05, 0.12865, 0.68359, 14.493, 59.6038))]:
        _, got = ferwerda96(grey(sc))
        for nm, g, w in zip(("Lwa", "Lwa_s", "k", "mp", "ms"), got, want):
            checks.append(("ferwerda96 x%g %s" % (sc, nm), g, w))
    px = [[1, 1, 4]] * 4 + [[30, 30, 30]] * 3 + [[30, 30, 1]] * 2
    o, A, B, lost = min_info_loss(px, 10.0)
    checks += [("MIL component A", A, 3.01444), ("MIL component B", B, 30.1444), ("MIL component lost", lost, 10),
               ("MIL [30,30,30]", o[4][0], 0.99521), ("MIL [1,1,4] b", o[0][2], 0.13269)]
    o, A, B, lost = min_info_loss(px, 10.0, "pixel")
    checks += [("MIL pixel A", A, 0.402453), ("MIL pixel B", B, 4.02453), ("MIL pixel lost", lost, 5),
               ("MIL pixel [1,1,4] r", o[0][0], 0.24848), ("MIL pixel [1,1,4] b", o[0][2], 0.99391)]
    sp = [[10, 5, 1], [100, 100, 100]]
    o, _ = schlick94(sp, p=50.0)
    checks += [("schlick ratio %d" % i, o[0][i], w) for i, w in enumerate([1, 0.65283, 0.13057])]
    o, _ = schlick94(sp, p=50.0, mode="channel")
    checks += [("schlick channel %d" % i, o[0][i], w) for i, w in enumerate([0.84746, 0.72464, 0.33557])]
    o, got = ferwerda96([[10e-3, 5e-3, 1e-3], [100e-3] * 3])
    checks += [("ferwerda colour k", got[2], 0.68359)]
    checks += [("ferwerda colour %d" % i, o[0][i], w) for i, w in enumerate([0.00449, 0.00376, 0.00318])]
    checks += [("ferwerda grey", o[1][0], 0.11933)]
    for x, p, s in [(-3, -0.72, -2.7352), (-1, -0.6352, -1.395), (0, -0.4075, -0.395), (1, 0.0302, 0.605),
                    (2, 0.745, 1.605)]:
        checks += [("log tp(%g)" % x, log_tp(x), p), ("log ts(%g)" % x, log_ts(x), s)]
    checks += [("tp(50)", tp(50.0), 3.08795)]
    for la, f in [(1e-3, 3.007), (0.1, 11.751), (10, 43.861), (1000, 49.084)]:
        checks.append(("acuity(%g)" % la, acuity(la), f))
    checks += [("sRGB 8-bit", [srgb8(n) for n in (0.02, 0.5, 1)], [39, 188, 255])]
    for name, got, want in checks:
        if isinstance(want, list):
            ok = got == want
        else:
            # The printed digits: half a unit of the last place, or 1e-5 relative (the tests' bound).
            text = repr(float(want))
            places = len(text.split(".")[1].rstrip("0")) if "e" not in text else 0
            ok = abs(got - want) <= max(0.5 * 10 ** -places, 1e-5 * abs(want))
        bad += not ok
        print("%-45s %-14s want %-10s %s" % (name, ("%.6g" % got) if not isinstance(got, list) else got, want,
                                            "ok" if ok else "DIFFERS"))
    print("%d differ" % bad)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
