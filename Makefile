# The two commands of the quick start. Both install what a fresh machine lacks first:
# rug builds GMP and MPFR from source, and GMP's build needs m4.

CARGO ?= cargo

.PHONY: paper test bench deps

# The main job: regenerate the paper's tables, figures and index.html into paper/ ("New Julia
# and Mandelbrot Sets for Jungck Ishikawa Iterates", Joshi, Chauhan and Negi).
paper: deps
	$(CARGO) run --release -p jungck-cli -- paper --out paper

# Every test of the workspace: unit tests, the cross-crate precision tests, the CLI contracts.
test: deps
	$(CARGO) test --workspace --release

bench: deps
	$(CARGO) bench

deps:
	@command -v m4 >/dev/null 2>&1 || { \
	  echo "installing m4 (needed to build GMP for rug)"; \
	  if [ "$$(id -u)" = 0 ]; then SUDO=; else SUDO=sudo; fi; \
	  $$SUDO apt-get update -qq && $$SUDO apt-get install -y -qq m4; }
