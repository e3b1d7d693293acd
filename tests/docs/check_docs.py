#!/usr/bin/env python3
"""Checks the documentation against the code, so that a renamed flag breaks the build, not the
reader.

  check_docs.py commands FBRL SOURCE_DIR   every `fbrl ...` command of docs/results.md and
                                           docs/guide/*.md: small ones are run, long ones are
                                           validated with --dry-run (every flag parsed and
                                           checked, nothing run) or, for the other commands,
                                           run in a scratch folder where a failure must not be
                                           a command-line error
  check_docs.py links SOURCE_DIR           every relative link of README.md and docs/**/*.md
                                           points to an existing file, and every #anchor to a
                                           heading of that file
  check_docs.py cli FBRL                   what these checks rely on: `--dry-run` of run and
                                           reproduce validates, prints and writes nothing, and
                                           `fbrl plot` scales each panel to what it plots

Commands are taken from code blocks (fenced or indented by 4 spaces) and joined over trailing
backslashes. A command with a synopsis ([optional] parts), an ellipsis or a shell glob is a
shape, not a command, and is skipped (and counted). Placeholders in capitals (--agent A,
--out DIR, --seed K, ...) get a value per flag (PLACEHOLDER below).
"""
import glob
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile

# Values for the capitalised placeholders of the docs, by the flag they follow.
PLACEHOLDER = {
    "--agent": "fba-pomcp",
    "--domain": "gridworld",
    "--seed": "1",
    "--tiger-edge-probability": "0.25",
    "--simulations": "100",
    "--particles": "100",
    "--runs": "2",
    "--episodes": "2",
    "--rollout": "preferred",
    "--mcmc-state-sampler": "blocked",
    "--trigger": "log-likelihood",
    "--sa-machines": "16",
}
# Domains whose every run is too long for a test (seconds per step): always validated only.
SLOW_DOMAINS = ("sysadmin", "rocksample")
# What CLI11 says when a command line does not parse: such a failure is always an error.
PARSE_ERRORS = ("were not expected", "is required", "Could not convert", "not in {",
                "The following argument", "requires at least", "Expected", "unknown")
SMALL_RUN = 10  # fbrl run with at most this many runs x episodes is run for real


def code_lines(path):
    """The lines of the code blocks of a Markdown file."""
    fenced = False
    out = []
    for line in open(path, encoding="utf-8"):
        line = line.rstrip("\n")
        if line.lstrip().startswith("```"):
            fenced = not fenced
            continue
        if fenced:
            out.append(line.strip())
        elif line.startswith("    ") and line.strip():
            out.append(line.strip())
        else:
            out.append("")
    return out


def commands_of(path):
    """(command, line text) for each fbrl command of the file's code blocks."""
    lines = code_lines(path)
    found = []
    i = 0
    while i < len(lines):
        line = lines[i]
        if line.startswith("$ "):
            line = line[2:]
        if line.startswith("build/release/apps/fbrl "):
            line = line[len("build/release/apps/"):]
        if line.startswith("fbrl ") and not line.startswith("fbrl: "):
            text = line
            while text.endswith("\\") and i + 1 < len(lines):
                i += 1
                text = text[:-1].rstrip() + " " + lines[i]
            found.append(text)
        i += 1
    return found


def is_shape(command):
    return "[" in command or "..." in command or "*" in command or "|" in command


def fill_placeholders(words, scratch):
    out = []
    for k, w in enumerate(words):
        prev = words[k - 1] if k > 0 else ""
        if re.fullmatch(r"[A-Z][A-Z_]*", w) and prev.startswith("--"):
            if prev in ("--out", "--prior-out"):
                w = os.path.join(scratch, "out-" + w.lower() + str(k))
            elif prev in PLACEHOLDER:
                w = PLACEHOLDER[prev]
            else:
                raise ValueError("no value for the placeholder %s of %s" % (w, prev))
        out.append(w)
    return out


def flag_value(words, flag):
    for k, w in enumerate(words[:-1]):
        if w == flag:
            return words[k + 1]
    return None


def number(text, default):
    try:
        return float(text)
    except (TypeError, ValueError):
        return default


def check_command(fbrl, command, scratch):
    """Returns (how, None) when the command is fine, (how, message) when it is not."""
    words = shlex.split(command, comments=True)
    words = fill_placeholders(words, scratch)
    sub = words[1] if len(words) > 1 else ""
    args = words[1:]
    how = "run"
    if sub == "run":
        size = number(flag_value(words, "--runs"), 1e9) * number(flag_value(words, "--episodes"), 1e9)
        if size > SMALL_RUN or flag_value(words, "--domain") in SLOW_DOMAINS:
            args = args + ["--dry-run"]
            how = "dry-run"
    elif sub == "reproduce":
        if flag_value(words, "--figure") != "selftest" or "--slurm" in words:
            args = args + ["--dry-run"]
            how = "dry-run"
    env = dict(os.environ, FBRL_TEST_DOCS="1")
    r = subprocess.run([fbrl] + args, cwd=scratch, capture_output=True, text=True, env=env,
                       timeout=300)
    if r.returncode == 0:
        return how, None
    message = (r.stderr.strip().splitlines() or ["(no message)"])[-1]
    if how == "run" and sub not in ("run", "reproduce") and r.returncode == 2 and not any(
            p in r.stderr for p in PARSE_ERRORS):
        # E.g. `fbrl plot results/x --out x.png` without the results: the command line parsed,
        # the inputs are missing. The flags are right, which is what is checked here.
        return "parsed", None
    return how, "exit %d: %s" % (r.returncode, message)


def check_commands(fbrl, source):
    docs = [os.path.join(source, "docs", "results.md")]
    docs += sorted(glob.glob(os.path.join(source, "docs", "guide", "*.md")))
    failures = 0
    counts = {}
    scratch = tempfile.mkdtemp(prefix="fbrl-docs-")
    try:
        # The docs' relative paths (domains/data/..., tests/bn/data/...) resolve from the scratch
        # folder, and everything a command writes stays in it.
        for name in ("domains", "tests", "examples"):
            os.symlink(os.path.join(source, name), os.path.join(scratch, name))
        for path in docs:
            for command in commands_of(path):
                where = os.path.relpath(path, source)
                if is_shape(command):
                    counts["shape"] = counts.get("shape", 0) + 1
                    continue
                try:
                    how, problem = check_command(fbrl, command, scratch)
                except (ValueError, subprocess.TimeoutExpired) as e:
                    how, problem = "error", str(e)
                counts[how] = counts.get(how, 0) + 1
                if problem:
                    failures += 1
                    print("FAIL %s: %s\n     %s" % (where, command, problem))
                else:
                    print("ok   %-8s %s: %s" % (how, where, command))
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    print("commands: " + ", ".join("%d %s" % (n, k) for k, n in sorted(counts.items())))
    if sum(n for k, n in counts.items() if k != "shape") == 0:
        print("FAIL: no command found")
        return 1
    return 1 if failures else 0


def anchor(heading):
    """GitHub's anchor of a Markdown heading."""
    text = re.sub(r"[`*_]", "", heading.strip().lower())
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors_of(path):
    found = set()
    fenced = False
    for line in open(path, encoding="utf-8"):
        if line.lstrip().startswith("```"):
            fenced = not fenced
        elif not fenced and re.match(r"#+ ", line):
            found.add(anchor(line.lstrip("#")))
    return found


def check_links(source):
    files = [os.path.join(source, "README.md")]
    files += sorted(glob.glob(os.path.join(source, "docs", "**", "*.md"), recursive=True))
    failures = 0
    links = 0
    for path in files:
        text = open(path, encoding="utf-8").read()
        for target in re.findall(r"\]\(([^)\s]+)\)", text):
            if re.match(r"[a-z]+:", target):
                continue  # http:, https:, mailto:
            links += 1
            file_part, _, fragment = target.partition("#")
            resolved = os.path.normpath(os.path.join(os.path.dirname(path), file_part)) \
                if file_part else path
            where = os.path.relpath(path, source)
            if not os.path.exists(resolved):
                print("FAIL %s: link to a missing file: %s" % (where, target))
                failures += 1
            elif fragment and resolved.endswith(".md") and fragment not in anchors_of(resolved):
                print("FAIL %s: link to a missing heading: %s" % (where, target))
                failures += 1
    print("%d relative links in %d files, %d broken" % (links, len(files), failures))
    return 1 if failures or links == 0 else 0


def expect(condition, what):
    if not condition:
        raise AssertionError(what)


def check_dry_run(fbrl, scratch):
    out = os.path.join(scratch, "dry")
    r = subprocess.run([fbrl, "run", "--domain", "gridworld", "--agent", "fba-pomcp", "--runs",
                        "30", "--episodes", "500", "--particles", "100", "--out", out,
                        "--dry-run"], capture_output=True, text=True)
    expect(r.returncode == 0, "run --dry-run failed: " + r.stderr)
    resolved = json.loads(r.stdout)
    expect(resolved["particles"] == 100 and resolved["horizon"] == 30,
           "run --dry-run printed %s" % r.stdout[:200])
    expect(not os.path.exists(out), "run --dry-run wrote " + out)
    r = subprocess.run([fbrl, "run", "--domain", "gridworld", "--agent", "fba-pomcp", "--runs",
                        "3", "--episodes", "5", "--particles", "-5", "--out", out, "--dry-run"],
                       capture_output=True, text=True)
    expect(r.returncode == 2 and "particles" in r.stderr,
           "run --dry-run accepted --particles -5: %d %s" % (r.returncode, r.stderr))
    r = subprocess.run([fbrl, "reproduce", "--figure", "1", "--preset", "quick", "--out", out,
                        "--dry-run"], capture_output=True, text=True)
    expect(r.returncode == 0, "reproduce --dry-run failed: " + r.stderr)
    lines = r.stdout.strip().splitlines()
    expect(len(lines) == 15, "reproduce --dry-run printed %d experiments, not 15" % len(lines))
    for line in lines:
        folder, _, params = line.partition(" ")
        expect(json.loads(params)["particles"] == 100, "quick is 100 particles: " + line)
    expect(not os.path.exists(out), "reproduce --dry-run wrote " + out)
    print("ok   --dry-run: run and reproduce validate and print, and write nothing")


def check_plot_range(fbrl, scratch):
    """Each panel's `set yrange` holds every moving average and every band from the first full
    window on, with at most a 5% margin each side (not gnuplot's autoscale, which also fits the
    noisy curves and wide bands of the first, partial windows and rounds out to tics)."""
    if not os.access("/usr/bin/gnuplot", os.X_OK) and not os.environ.get("FBRL_GNUPLOT"):
        print("skip plot range: no gnuplot")
        return
    window = 5
    for agent in ("bayes-coin", "random"):
        subprocess.run([fbrl, "run", "--domain", "coin", "--agent", agent, "--runs", "6",
                        "--episodes", "30", "--quiet", "--out",
                        os.path.join(scratch, "coin", agent)], check=True, capture_output=True)
    png = os.path.join(scratch, "coin.png")
    subprocess.run([fbrl, "plot", os.path.join(scratch, "coin"), "--moving-average", str(window),
                    "--out", png], check=True, capture_output=True)
    script = open(os.path.join(scratch, "coin.gp")).read()
    ranges = re.findall(r"^set yrange \[([^:\]]+):([^\]]+)\]$", script, flags=re.M)
    expect(len(ranges) == 1, "one panel, one `set yrange`; found %d" % len(ranges))
    low, high = float(ranges[0][0]), float(ranges[0][1])
    shown, early = [], []
    for block in re.findall(r"<< EOD\n(.*?)EOD", script, flags=re.S):
        for row in block.strip().splitlines():
            e, mean, lo, hi = row.split()
            (shown if int(e) >= window - 1 else early).extend([float(mean), float(lo), float(hi)])
    extent = max(shown) - min(shown)
    expect(low <= min(shown) and max(shown) <= high, "a plotted value outside the y-range")
    expect(high - low <= 1.1 * extent * (1 + 1e-4), "the y-range is wider than what is plotted")
    expect(min(early) < low or max(early) > high,
           "the partial windows' bands should reach beyond the range in this setting")
    print("ok   plot: the y-range [%g, %g] fits the plotted values" % (low, high))


def check_cli(fbrl):
    scratch = tempfile.mkdtemp(prefix="fbrl-cli-")
    try:
        check_dry_run(fbrl, scratch)
        check_plot_range(fbrl, scratch)
    except AssertionError as e:
        print("FAIL " + str(e))
        return 1
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    return 0


def main(argv):
    if len(argv) == 4 and argv[1] == "commands":
        return check_commands(os.path.abspath(argv[2]), os.path.abspath(argv[3]))
    if len(argv) == 3 and argv[1] == "cli":
        return check_cli(os.path.abspath(argv[2]))
    if len(argv) == 3 and argv[1] == "links":
        return check_links(os.path.abspath(argv[2]))
    print(__doc__)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv))
