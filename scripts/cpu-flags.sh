# Sourced by the build scripts: .cargo/config.toml builds for x86-64-v3; on a CPU that
# lacks one of its features, build for baseline x86-64 instead (a v3 binary would die
# with SIGILL there). A RUSTFLAGS the user set is left alone.
if [ -z "${RUSTFLAGS+set}" ] && [ "$(uname -m)" = x86_64 ]; then
  for f in avx2 bmi1 bmi2 f16c fma abm movbe; do
    if ! grep -qw "$f" /proc/cpuinfo 2>/dev/null; then
      echo "build: this CPU lacks $f (x86-64-v3): building for baseline x86-64" >&2
      export RUSTFLAGS="-C target-cpu=x86-64"
      break
    fi
  done
fi
