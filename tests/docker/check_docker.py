#!/usr/bin/env python3
"""Checks of docker/ that need no Docker engine (tests/docker/CMakeLists.txt).

  check_docker.py --repo DIR [--docker-compose EXE] [--check-pbtxt EXE
                  --descriptor-set SET] GROUP

GROUP:
  compose     every docker/compose.*.yml, and the monitoring overlay on top of
              each of the others, through `docker-compose config -q`; every
              compose file is named in docs/ with its command.
  references  in the resolved compose files: build contexts and Dockerfiles,
              bind-mount sources, named volumes, images pinned by tag (never
              `latest`, never untagged), the programs the commands run (a
              CMake target or a package the Dockerfile installs), image paths
              (/opt/navsafe/...) mapped back to the repository, NAVSAFE_*
              variables that some code reads; in the Dockerfile: base images
              pinned, COPY sources and scripts present, .dockerignore keeping
              the sources; docker/configs/*.pbtxt parse against their protos
              and the files they name exist in the image layout.
  cli         every --flag and subcommand the compose files pass to a navsafe
              program appears as a literal in that program's sources.
  monitoring  Grafana dashboard JSON and provisioning YAML, Prometheus config
              (promtool), metric names and labels the dashboard queries are
              ones the evaluator exports, the scrape target is the evaluator
              service and port.
  qos         docker/qos-udp-only.awk turns configs/qos/navsafe_qos.xml into a
              file whose Discovery Server participant is UDP-only and which is
              otherwise identical.
  selftest    the checks above reject broken inputs (untagged or `latest`
              images, missing volume sources, contexts, config paths, unknown
              programs and flags, SHM left in the container QoS, a dashboard
              querying an unknown metric).

Exit status 0 when every check passes, 1 with one line per problem otherwise.
"""

import argparse
import copy
import fnmatch
import glob
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET

try:
    import yaml  # python3-yaml, a dependency of Debian's docker-compose
except ImportError:  # reported by the groups that need it
    yaml = None

IMAGE_ROOT = "/opt/navsafe"
NAVSAFE_PROGRAMS_FROM_PACKAGES = {"fast-discovery-server": "fastdds-tools"}
SHELLS = {"sh", "bash"}
# Programs of the image that are scripts, not CMake targets.
IMAGE_SCRIPTS = {"navsafe-entrypoint": "docker/entrypoint.sh"}


class Problems:
    def __init__(self):
        self.items = []

    def add(self, where, what):
        self.items.append(f"{where}: {what}")

    def extend(self, other):
        self.items.extend(other.items)

    def __bool__(self):
        return bool(self.items)


# ----------------------------------------------------------------- helpers --

def repo_files(repo, pattern):
    return sorted(glob.glob(os.path.join(repo, pattern)))


def compose_files(repo):
    return repo_files(repo, "docker/compose.*.yml")


def is_overlay(path):
    return os.path.basename(path) == "compose.monitoring.yml"


def clean_env():
    env = {k: v for k, v in os.environ.items()
           if not k.startswith("NAVSAFE_") and not k.startswith("COMPOSE_")
           and not k.startswith("GRAFANA_")}
    env["COMPOSE_PROJECT_NAME"] = "navsafecheck"
    return env


def run_compose(exe, files, quiet):
    args = [exe]
    for f in files:
        args += ["-f", f]
    args += ["config"] + (["-q"] if quiet else [])
    try:
        p = subprocess.run(args, capture_output=True, text=True, env=clean_env(), timeout=60)
    except FileNotFoundError:
        return 127, "", f"{exe} not found (scripts/setup.sh installs docker-compose)"
    return p.returncode, p.stdout, p.stderr


def resolved(exe, files):
    rc, out, err = run_compose(exe, files, quiet=False)
    if rc != 0:
        return None, err.strip() or out.strip()
    return yaml.safe_load(out), ""


def cmake_executables(repo):
    """name -> list of source files (absolute) of every add_executable."""
    exes = {}
    for root, dirs, files in os.walk(repo):
        dirs[:] = [d for d in dirs if not d.startswith("build") and not d.startswith(".")]
        if "CMakeLists.txt" not in files:
            continue
        path = os.path.join(root, "CMakeLists.txt")
        with open(path, encoding="utf-8") as f:
            text = re.sub(r"#[^\n]*", "", f.read())
        for m in re.finditer(r"add_executable\(\s*([A-Za-z0-9_.+-]+)\s+([^)]*)\)", text):
            srcs = [s for s in m.group(2).split() if not s.startswith("${")]
            exes[m.group(1)] = [os.path.normpath(os.path.join(root, s)) for s in srcs]
    return exes


def program_sources(repo, exes, name):
    """Every .cpp/.cc/.h of the module that builds the program (its top-level
    directory: the CLI may be parsed by a helper in the module's library,
    e.g. evaluator/src/dds_cli.cpp for navsafe-eval's DDS subcommands)."""
    out = set()
    for s in exes.get(name, []):
        rel = os.path.relpath(s, repo)
        module = os.path.join(repo, rel.split(os.sep)[0])
        for ext in ("cpp", "cc", "h"):
            out.update(glob.glob(os.path.join(module, "**", "*." + ext), recursive=True))
    return sorted(out)


def read(path):
    with open(path, encoding="utf-8", errors="replace") as f:
        return f.read()


def image_path_to_repo(repo, path):
    """/opt/navsafe/... inside the image -> the repository file it comes from
    (docker/stage.sh's layout), or None when not under /opt/navsafe."""
    if not path.startswith(IMAGE_ROOT + "/"):
        return None
    rel = path[len(IMAGE_ROOT) + 1:]
    if rel.startswith("configs/docker/"):
        return os.path.join(repo, "docker/configs", rel[len("configs/docker/"):])
    if rel == "configs/qos/navsafe_qos_containers.xml":
        return os.path.join(repo, "configs/qos/navsafe_qos.xml")  # derived at build
    if rel.startswith("configs/") or rel.startswith("policies/"):
        return os.path.join(repo, rel)
    if rel.startswith("bin/"):
        return "program:" + rel[len("bin/"):]
    return None


def split_invocations(command, programs):
    """Command (list or string) -> [(program, [args])] for every known program
    it runs, looking inside `sh -c SCRIPT` too."""
    if isinstance(command, str):
        tokens = shlex.split(command)
    else:
        tokens = [str(t) for t in (command or [])]
    if not tokens:
        return []
    if tokens[0] in SHELLS and len(tokens) >= 3 and tokens[1] == "-c":
        lex = shlex.shlex(tokens[2], posix=True, punctuation_chars=";&|")
        lex.whitespace_split = True
        script = list(lex)
        calls, cur = [], None
        for t in script:
            if t in (";", "&&", "||", "|", "&"):
                cur = None
                continue
            if t in programs:
                cur = (t, [])
                calls.append(cur)
            elif cur is not None:
                cur[1].append(t)
        return calls
    return [(tokens[0], tokens[1:])]


def uses_navsafe_image(svc):
    """Services built from docker/Dockerfile (or running a navsafe image)."""
    image = str(svc.get("image") or "")
    return svc.get("build") is not None or image.split("/")[-1].startswith("navsafe")


def image_tag_problem(image):
    """None when `image` names a tag (not latest) or a digest."""
    if "@sha256:" in image:
        return None
    last = image.rsplit("/", 1)[-1]
    if ":" not in last:
        return "is not pinned by tag (untagged means latest)"
    tag = last.rsplit(":", 1)[1]
    if tag == "" or tag == "latest":
        return "uses the tag 'latest'"
    if "$" in tag:
        return "has an unresolved tag"
    return None


def env_dict(env):
    if isinstance(env, dict):
        return {k: ("" if v is None else str(v)) for k, v in env.items()}
    out = {}
    for e in env or []:
        k, _, v = str(e).partition("=")
        out[k] = v
    return out


def navsafe_variables_read(repo):
    """NAVSAFE_* names read by the code (getenv) or the image's entrypoint."""
    names = set()
    for root, dirs, files in os.walk(repo):
        dirs[:] = [d for d in dirs if not d.startswith("build") and not d.startswith(".")]
        for fn in files:
            if fn.endswith((".cpp", ".cc", ".h")):
                names.update(re.findall(r'getenv\(\s*"(NAVSAFE_[A-Z0-9_]+)"', read(os.path.join(root, fn))))
    ep = os.path.join(repo, "docker/entrypoint.sh")
    if os.path.exists(ep):
        names.update(re.findall(r"\$\{?(NAVSAFE_[A-Z0-9_]+)", read(ep)))
    return names


# ---------------------------------------------------------------- compose --

def check_compose(repo, exe):
    p = Problems()
    files = compose_files(repo)
    if len(files) < 4:
        p.add("docker/", f"expected the demo, train, planner and monitoring compose files, found {len(files)}")
    docs = "".join(read(d) for d in repo_files(repo, "docs/*.md"))
    for f in files:
        rel = os.path.relpath(f, repo)
        rc, out, err = run_compose(exe, [f], quiet=True)
        if rc != 0:
            p.add(rel, f"docker-compose config failed: {(err or out).strip()}")
        if not re.search(r"docker[- ]compose[^\n`]*-f " + re.escape(rel), docs):
            p.add(rel, "no command starting it in docs/*.md")
    overlays = [f for f in files if is_overlay(f)]
    bases = [f for f in files if not is_overlay(f)]
    for o in overlays:
        for b in bases:
            combo = f"{os.path.relpath(b, repo)} + {os.path.relpath(o, repo)}"
            rc, out, err = run_compose(exe, [b, o], quiet=True)
            if rc != 0:
                p.add(combo, f"docker-compose config failed: {(err or out).strip()}")
    return p


# ------------------------------------------------------------- references --

def check_service_references(repo, rel, cfg, exes, dockerfile_text, variables):
    """Problems of one resolved compose config (`docker-compose config` output)."""
    p = Problems()
    services = cfg.get("services") or {}
    declared_volumes = set((cfg.get("volumes") or {}).keys())
    programs = set(exes) | set(NAVSAFE_PROGRAMS_FROM_PACKAGES) | set(IMAGE_SCRIPTS)
    image_dirs = set(re.findall(r"/var/lib/navsafe/([A-Za-z0-9_.-]+)", dockerfile_text))
    for name, svc in sorted(services.items()):
        where = f"{rel}: service {name}"
        image = svc.get("image")
        build = svc.get("build")
        if image is None and build is None:
            p.add(where, "has neither image nor build")
        if image is not None:
            why = image_tag_problem(str(image))
            if why:
                p.add(where, f"image '{image}' {why}")
        if build is not None:
            ctx = build if isinstance(build, str) else build.get("context", ".")
            if not os.path.isdir(ctx):
                p.add(where, f"build context '{ctx}' does not exist")
            else:
                df = "Dockerfile" if isinstance(build, str) else build.get("dockerfile", "Dockerfile")
                if not os.path.isfile(os.path.join(ctx, df)):
                    p.add(where, f"Dockerfile '{df}' does not exist in '{ctx}'")
        mounts = []
        for v in svc.get("volumes") or []:
            if isinstance(v, str):
                parts = v.split(":")
                src, target = parts[0], parts[1] if len(parts) > 1 else parts[0]
                kind = "bind" if src.startswith(("/", ".", "~")) else "volume"
            else:
                src, target, kind = v.get("source"), v.get("target"), v.get("type")
            mounts.append(target)
            if kind == "bind":
                if not src or not os.path.exists(src):
                    p.add(where, f"bind-mount source '{src}' does not exist")
            elif kind == "volume" and src and src not in declared_volumes:
                p.add(where, f"named volume '{src}' is not declared")
        env = env_dict(svc.get("environment"))
        for k, v in env.items():
            if k.startswith("NAVSAFE_") and k not in variables:
                p.add(where, f"environment {k} is read by no code (getenv) nor the entrypoint")
            if k == "NAVSAFE_QOS_FILE" or v.startswith(IMAGE_ROOT + "/"):
                mapped = image_path_to_repo(repo, v)
                if mapped and not mapped.startswith("program:") and not os.path.exists(mapped):
                    p.add(where, f"{k}={v}: {os.path.relpath(mapped, repo)} does not exist")
        command = svc.get("command")
        if uses_navsafe_image(svc) and not command:
            p.add(where, "runs the image's default command (set one)")
        if not uses_navsafe_image(svc) or not command:
            continue
        calls = split_invocations(command, programs)
        if not calls:
            p.add(where, f"command {command!r} runs no known program")
        for prog, args in calls:
            if prog not in programs:
                p.add(where, f"program '{prog}' is neither a CMake target nor installed by the Dockerfile")
            elif prog in NAVSAFE_PROGRAMS_FROM_PACKAGES and \
                    NAVSAFE_PROGRAMS_FROM_PACKAGES[prog] not in dockerfile_text:
                p.add(where, f"'{prog}' needs package {NAVSAFE_PROGRAMS_FROM_PACKAGES[prog]} in the runtime image")
            for a in args:
                val = a.split("=", 1)[1] if a.startswith("--") and "=" in a else a
                if val.startswith(IMAGE_ROOT + "/"):
                    mapped = image_path_to_repo(repo, val)
                    if mapped is None:
                        p.add(where, f"path '{val}' is not part of the image layout (docker/stage.sh)")
                    elif mapped.startswith("program:"):
                        if mapped[len("program:"):] not in programs:
                            p.add(where, f"'{val}' is not a program of the image")
                    elif not os.path.exists(mapped):
                        p.add(where, f"'{val}' comes from {os.path.relpath(mapped, repo)}, which does not exist")
                elif val.startswith("/var/lib/navsafe/"):
                    sub = val[len("/var/lib/navsafe/"):].split("/")[0]
                    under_mount = any(val == m or val.startswith(m.rstrip("/") + "/") for m in mounts)
                    if sub not in image_dirs and not under_mount:
                        p.add(where, f"'{val}' is neither created by the Dockerfile nor on a volume")
    return p


def check_dockerfile(repo):
    p = Problems()
    path = os.path.join(repo, "docker/Dockerfile")
    if not os.path.isfile(path):
        p.add("docker/Dockerfile", "missing")
        return p, ""
    text = read(path)
    logical = re.sub(r"\\\n", " ", text)
    stages = []
    for line in logical.splitlines():
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        word, _, rest = s.partition(" ")
        word = word.upper()
        if word == "FROM":
            parts = rest.split()
            base = parts[0]
            if base not in stages:
                why = image_tag_problem(base)
                if why:
                    p.add("docker/Dockerfile", f"FROM {base} {why}")
            if len(parts) >= 3 and parts[1].upper() == "AS":
                stages.append(parts[2])
        elif word in ("COPY", "ADD"):
            args = [a for a in rest.split() if not a.startswith("--")]
            if "--from=" in rest:
                continue
            for src in args[:-1]:
                if src != "." and not glob.glob(os.path.join(repo, src)):
                    p.add("docker/Dockerfile", f"{word} source '{src}' does not exist")
    for ref in sorted(set(re.findall(r"\b((?:scripts|docker)/[A-Za-z0-9_.-]+)", logical))):
        if not os.path.exists(os.path.join(repo, ref)):
            p.add("docker/Dockerfile", f"refers to '{ref}', which does not exist")
    if "useradd" not in text or not re.search(r"^USER\s+(?!root\b)\S+", text, re.M):
        p.add("docker/Dockerfile", "the runtime stage must run as a non-root user")
    if "--no-install-recommends" not in text:
        p.add("docker/Dockerfile", "apt-get install without --no-install-recommends")
    if "NAVSAFE_SETUP_MINIMAL=1" not in text or "scripts/setup.sh" not in text:
        p.add("docker/Dockerfile", "the build stage must run scripts/setup.sh with NAVSAFE_SETUP_MINIMAL=1")
    # .dockerignore keeps what the build needs.
    ign = os.path.join(repo, ".dockerignore")
    if not os.path.isfile(ign):
        p.add(".dockerignore", "missing")
    else:
        pats = [l.strip() for l in read(ign).splitlines() if l.strip() and not l.startswith("#")]
        needed = ["CMakeLists.txt", "common", "idl", "server", "agent", "evaluator", "configs",
                  "scripts", "docker", "docker/stage.sh", "docker/entrypoint.sh",
                  "docker/qos-udp-only.awk", "docker/configs"]
        if os.path.isdir(os.path.join(repo, "policies")):
            needed.append("policies")
        for n in needed:
            for pat in pats:
                if pat.startswith("!"):
                    continue
                if fnmatch.fnmatch(n, pat.rstrip("/")) or fnmatch.fnmatch(n.split("/")[0], pat.rstrip("/")):
                    p.add(".dockerignore", f"pattern '{pat}' excludes '{n}', which the image build needs")
    return p, text


def check_docker_configs(repo, check_pbtxt, descriptor_set):
    p = Problems()
    kinds = {"server-": "navsafe.server_config.ServerConfig", "agent-": "navsafe.agent.pb.AgentConfig"}
    files = repo_files(repo, "docker/configs/*.pbtxt")
    if not files:
        p.add("docker/configs", "no configs")
    for f in files:
        base = os.path.basename(f)
        msg = next((m for pre, m in kinds.items() if base.startswith(pre)), None)
        rel = os.path.relpath(f, repo)
        if msg is None:
            p.add(rel, "name must start with server- or agent-")
            continue
        if not check_pbtxt or not descriptor_set:
            p.add(rel, "cannot be parsed: --check-pbtxt/--descriptor-set not given")
            continue
        r = subprocess.run([check_pbtxt, descriptor_set, msg, f], capture_output=True, text=True)
        if r.returncode != 0:
            p.add(rel, f"not a valid {msg}: {r.stderr.strip()}")
            continue
        image_dir = IMAGE_ROOT + "/configs/docker"
        for line in r.stdout.splitlines():
            _, field, value = line.split("\t", 2)
            if not value:
                continue
            in_image = os.path.normpath(value if value.startswith("/") else os.path.join(image_dir, value))
            mapped = image_path_to_repo(repo, in_image)
            if mapped is None or mapped.startswith("program:") or not os.path.exists(mapped):
                p.add(rel, f"{field} '{value}' -> {in_image} is not in the image")
    # Rollout size of the learner = default server replicas x envs per server.
    agent = os.path.join(repo, "docker/configs/agent-dz-table1.pbtxt")
    server = os.path.join(repo, "docker/configs/server-train.pbtxt")
    train = os.path.join(repo, "docker/compose.train.yml")
    if all(os.path.exists(x) for x in (agent, server, train)) and yaml is not None:
        m_agent = re.search(r"ppo\s*\{[^}]*?\bnum_envs:\s*(\d+)", read(agent))
        m_server = re.search(r"^num_envs:\s*(\d+)", read(server), re.M)
        svc = (yaml.safe_load(read(train)).get("services") or {}).get("server", {})
        scale = int(svc.get("scale", 1))
        if m_agent and m_server:
            if int(m_agent.group(1)) != scale * int(m_server.group(1)):
                p.add("docker/configs/agent-dz-table1.pbtxt",
                      f"ppo.num_envs {m_agent.group(1)} != {scale} servers x {m_server.group(1)} envs "
                      "(compose.train.yml's scale x server-train.pbtxt's num_envs)")
        else:
            p.add("docker/configs", "cannot read ppo.num_envs / num_envs")
    return p


def check_references(repo, exe, check_pbtxt, descriptor_set):
    p = Problems()
    dp, dockerfile_text = check_dockerfile(repo)
    p.extend(dp)
    exes = cmake_executables(repo)
    variables = navsafe_variables_read(repo)
    for f in compose_files(repo):
        rel = os.path.relpath(f, repo)
        cfg, err = resolved(exe, [f])
        if cfg is None:
            p.add(rel, f"docker-compose config failed: {err}")
            continue
        p.extend(check_service_references(repo, rel, cfg, exes, dockerfile_text, variables))
    p.extend(check_docker_configs(repo, check_pbtxt, descriptor_set))
    return p


# -------------------------------------------------------------------- cli --

def check_cli_config(repo, rel, cfg, exes):
    p = Problems()
    programs = set(exes) | set(NAVSAFE_PROGRAMS_FROM_PACKAGES)
    for name, svc in sorted((cfg.get("services") or {}).items()):
        if not uses_navsafe_image(svc):
            continue  # official images (Prometheus, Grafana) have their own CLIs
        for prog, args in split_invocations(svc.get("command"), programs):
            if prog not in exes:
                if prog not in NAVSAFE_PROGRAMS_FROM_PACKAGES:
                    p.add(f"{rel}: service {name}", f"'{prog}' is not built by any CMake target")
                continue
            srcs = program_sources(repo, exes, prog)
            text = "".join(read(s) for s in srcs if os.path.exists(s))
            if not text:
                p.add(f"{rel}: service {name}", f"no sources found for '{prog}'")
                continue
            wanted = []
            if args and not args[0].startswith("-") and not args[0].startswith("$"):
                wanted.append(("subcommand", args[0]))
            wanted += [("flag", a.split("=", 1)[0]) for a in args if a.startswith("--")]
            for kind, w in wanted:
                if f'"{w}"' not in text:
                    module = os.path.relpath(srcs[0], repo).split(os.sep)[0]
                    p.add(f"{rel}: service {name}",
                          f"{prog}: {kind} '{w}' does not appear in its sources ({module}/)")
    return p


def check_cli(repo, exe):
    p = Problems()
    exes = cmake_executables(repo)
    for f in compose_files(repo):
        rel = os.path.relpath(f, repo)
        cfg, err = resolved(exe, [f])
        if cfg is None:
            p.add(rel, f"docker-compose config failed: {err}")
            continue
        p.extend(check_cli_config(repo, rel, cfg, exes))
    return p


# ------------------------------------------------------------- monitoring --

def exported_metrics(repo):
    text = "".join(read(s) for s in repo_files(repo, "evaluator/src/*.cpp"))
    return set(re.findall(r"(navsafe_[a-z0-9_]+)", text)), text


def check_dashboard(dash, where, metrics, source_text, datasource_uids):
    p = Problems()
    for key in ("uid", "title", "panels", "schemaVersion"):
        if key not in dash:
            p.add(where, f"missing '{key}'")
    variables = {}
    for v in (dash.get("templating") or {}).get("list", []):
        variables[v.get("name")] = [o.get("value") for o in v.get("options", [])]
    exprs = []
    boxes = []
    for panel in dash.get("panels", []):
        title = panel.get("title", "?")
        gp = panel.get("gridPos") or {}
        if not all(k in gp for k in ("x", "y", "w", "h")):
            p.add(where, f"panel '{title}' has no complete gridPos")
        else:
            if gp["x"] + gp["w"] > 24:
                p.add(where, f"panel '{title}' is wider than the 24-column grid")
            for (t2, g2) in boxes:
                if gp["x"] < g2["x"] + g2["w"] and g2["x"] < gp["x"] + gp["w"] and \
                        gp["y"] < g2["y"] + g2["h"] and g2["y"] < gp["y"] + gp["h"]:
                    p.add(where, f"panels '{title}' and '{t2}' overlap")
            boxes.append((title, gp))
        targets = panel.get("targets") or []
        if panel.get("type") != "row" and not targets:
            p.add(where, f"panel '{title}' has no query")
        for t in targets:
            ds = (t.get("datasource") or panel.get("datasource") or {})
            if ds.get("uid") not in datasource_uids:
                p.add(where, f"panel '{title}' uses data source uid '{ds.get('uid')}', not a provisioned one")
            expr = t.get("expr", "")
            if not expr:
                p.add(where, f"panel '{title}' has an empty query")
            exprs.append(expr)
            for m in re.findall(r"\b(navsafe_[a-z0-9_]+)", expr):
                if m not in metrics:
                    p.add(where, f"panel '{title}' queries '{m}', which the evaluator does not export")
            for label, value in re.findall(r'([a-z_]+)=~?"([^"]*)"', expr):
                if f'{label}=\\"' not in source_text and f'{label}="' not in source_text:
                    p.add(where, f"panel '{title}': label '{label}' is not exported")
                m = re.fullmatch(r"\$(\w+)", value)
                values = variables.get(m.group(1), []) if m else [value]
                if m and m.group(1) not in variables:
                    p.add(where, f"panel '{title}' uses undefined variable ${m.group(1)}")
                for val in values:
                    if val not in source_text:
                        p.add(where, f"panel '{title}': {label}=\"{val}\" never appears in the evaluator")
            for label in re.findall(r"\{\{\s*([a-z_]+)\s*\}\}", t.get("legendFormat", "")):
                if f'{label}=\\"' not in source_text and f'{label}="' not in source_text:
                    p.add(where, f"panel '{title}': legend label '{label}' is not exported")
    joined = " ".join(exprs)
    for needed in ("navsafe_eval_success_rate", "navsafe_eval_collision_rate",
                   "navsafe_eval_zone_time_seconds", "navsafe_eval_steps_per_second"):
        if needed not in joined:
            p.add(where, f"no panel shows {needed}")
    return p


def evaluator_port(command):
    """The HTTP port navsafe-eval is told to listen on (--port P or
    --http ADDR:P, also inside sh -c), as a string; None when not given."""
    for prog, args in split_invocations(command, {"navsafe-eval"}):
        for i, a in enumerate(args[:-1]):
            if a == "--port":
                return args[i + 1]
            if a == "--http":
                return args[i + 1].rsplit(":", 1)[-1]
    return None


def check_monitoring(repo):
    p = Problems()
    if yaml is None:
        p.add("python3", "PyYAML is missing (apt-get install python3-yaml)")
        return p
    mon = os.path.join(repo, "docker/monitoring")
    prov = os.path.join(mon, "grafana/provisioning")
    uids = set()
    ds_files = repo_files(repo, "docker/monitoring/grafana/provisioning/datasources/*.yml")
    if not ds_files:
        p.add("docker/monitoring", "no Grafana data source provisioning")
    for f in ds_files:
        rel = os.path.relpath(f, repo)
        try:
            doc = yaml.safe_load(read(f))
        except yaml.YAMLError as e:
            p.add(rel, f"not YAML: {e}")
            continue
        if doc.get("apiVersion") != 1:
            p.add(rel, "apiVersion must be 1")
        for ds in doc.get("datasources") or []:
            uids.add(ds.get("uid"))
            if ds.get("type") != "prometheus":
                p.add(rel, f"data source '{ds.get('name')}' is not prometheus")
            if not re.fullmatch(r"http://prometheus:9090/?", str(ds.get("url", ""))):
                p.add(rel, f"url '{ds.get('url')}' is not the compose service prometheus:9090")
    dash_dirs_provisioned = []
    for f in repo_files(repo, "docker/monitoring/grafana/provisioning/dashboards/*.yml"):
        rel = os.path.relpath(f, repo)
        try:
            doc = yaml.safe_load(read(f))
        except yaml.YAMLError as e:
            p.add(rel, f"not YAML: {e}")
            continue
        if doc.get("apiVersion") != 1:
            p.add(rel, "apiVersion must be 1")
        for prv in doc.get("providers") or []:
            if prv.get("type") != "file":
                p.add(rel, f"provider '{prv.get('name')}' is not of type file")
            dash_dirs_provisioned.append((prv.get("options") or {}).get("path"))
    if not dash_dirs_provisioned:
        p.add("docker/monitoring", "no Grafana dashboard provider")
    metrics, source_text = exported_metrics(repo)
    dashes = repo_files(repo, "docker/monitoring/grafana/dashboards/*.json")
    if not dashes:
        p.add("docker/monitoring", "no dashboard JSON")
    for f in dashes:
        rel = os.path.relpath(f, repo)
        try:
            dash = json.loads(read(f))
        except json.JSONDecodeError as e:
            p.add(rel, f"not JSON: {e}")
            continue
        p.extend(check_dashboard(dash, rel, metrics, source_text, uids))
    # The overlay mounts the provisioning and dashboards where they are read.
    overlay = os.path.join(repo, "docker/compose.monitoring.yml")
    if os.path.exists(overlay):
        doc = yaml.safe_load(read(overlay))
        services = doc.get("services") or {}
        graf = services.get("grafana", {})
        targets = {}
        for v in graf.get("volumes", []):
            parts = str(v).split(":")
            if len(parts) >= 2:
                targets[parts[1]] = os.path.normpath(os.path.join(repo, "docker", parts[0]))
        if targets.get("/etc/grafana/provisioning") != os.path.normpath(prov):
            p.add("docker/compose.monitoring.yml", "grafana must mount monitoring/grafana/provisioning at /etc/grafana/provisioning")
        for d in dash_dirs_provisioned:
            if targets.get(d) != os.path.normpath(os.path.join(mon, "grafana/dashboards")):
                p.add("docker/compose.monitoring.yml", f"the provider's path {d} is not the mounted dashboards directory")
        home = env_dict(graf.get("environment")).get("GF_DASHBOARDS_DEFAULT_HOME_DASHBOARD_PATH")
        if home:
            d, b = os.path.split(home)
            if d not in targets or not os.path.exists(os.path.join(targets[d], b)):
                p.add("docker/compose.monitoring.yml", f"home dashboard {home} is not mounted")
        for s in ("prometheus", "grafana"):
            if s not in services:
                p.add("docker/compose.monitoring.yml", f"no service {s}")
    # Prometheus config: promtool, and the target is the evaluator.
    prom = os.path.join(mon, "prometheus.yml")
    if not os.path.exists(prom):
        p.add("docker/monitoring/prometheus.yml", "missing")
        return p
    promtool = shutil.which("promtool")
    if promtool is None:
        p.add("promtool", "not found (Debian's prometheus package, installed by scripts/setup.sh)")
    else:
        r = subprocess.run([promtool, "check", "config", prom], capture_output=True, text=True)
        if r.returncode != 0:
            p.add("docker/monitoring/prometheus.yml", f"promtool: {(r.stdout + r.stderr).strip()}")
    cfg = yaml.safe_load(read(prom))
    targets = [t for sc in cfg.get("scrape_configs", []) for stc in sc.get("static_configs", [])
               for t in stc.get("targets", [])]
    for base in compose_files(repo):
        if is_overlay(base):
            continue
        doc = yaml.safe_load(read(base))
        services = doc.get("services") or {}
        for t in targets:
            host, _, port = t.partition(":")
            if host not in services:
                p.add(os.path.relpath(base, repo), f"scrape target {t}: no service '{host}'")
                continue
            if evaluator_port(services[host].get("command")) != port:
                p.add(os.path.relpath(base, repo), f"scrape target {t}: {host} does not listen on port {port}")
    return p


# -------------------------------------------------------------------- qos --

def transports_of(root):
    kinds = {}
    ns = ""
    if root.tag.startswith("{"):
        ns = root.tag[: root.tag.index("}") + 1]
    for td in root.iter(ns + "transport_descriptor"):
        kinds[td.findtext(ns + "transport_id")] = td.findtext(ns + "type")
    return kinds, ns


def strip_user_transports(root, ns, profile):
    root = copy.deepcopy(root)
    for part in root.iter(ns + "participant"):
        if part.get("profile_name") == profile:
            for ut in part.iter(ns + "userTransports"):
                for t in list(ut):
                    ut.remove(t)
    return root


def canonical(root):
    for el in root.iter():
        if el.text is not None:
            el.text = el.text.strip()
        if el.tail is not None:
            el.tail = el.tail.strip()
    return ET.tostring(root)


def check_qos_text(source_xml, derived_xml, where, profile="navsafe.participant.discovery"):
    p = Problems()
    try:
        src = ET.fromstring(source_xml)
    except ET.ParseError as e:
        p.add("configs/qos/navsafe_qos.xml", f"not XML: {e}")
        return p
    try:
        out = ET.fromstring(derived_xml)
    except ET.ParseError as e:
        p.add(where, f"not XML: {e}")
        return p
    kinds, ns = transports_of(out)
    found = False
    for part in out.iter(ns + "participant"):
        ids = [t.text for ut in part.iter(ns + "userTransports") for t in ut]
        for i in ids:
            if i not in kinds:
                p.add(where, f"participant {part.get('profile_name')} uses undefined transport {i}")
        if part.get("profile_name") == profile:
            found = True
            types = [kinds.get(i) for i in ids]
            if "SHM" in types:
                p.add(where, f"{profile} still uses shared memory")
            if "UDPv4" not in types:
                p.add(where, f"{profile} has no UDPv4 transport")
            builtin = part.find(f".//{ns}useBuiltinTransports")
            if builtin is None or builtin.text.strip() != "false":
                p.add(where, f"{profile} must set useBuiltinTransports false (the builtin set has SHM)")
    if not found:
        p.add(where, f"no participant profile {profile}")
    if canonical(strip_user_transports(src, ns, profile)) != canonical(strip_user_transports(out, ns, profile)):
        p.add(where, "differs from configs/qos/navsafe_qos.xml outside the discovery participant's transports")
    return p


def check_qos(repo):
    p = Problems()
    src = os.path.join(repo, "configs/qos/navsafe_qos.xml")
    awk = os.path.join(repo, "docker/qos-udp-only.awk")
    r = subprocess.run(["awk", "-f", awk, src], capture_output=True, text=True)
    if r.returncode != 0:
        p.add("docker/qos-udp-only.awk", f"failed: {r.stderr.strip()}")
        return p
    p.extend(check_qos_text(read(src), r.stdout, "navsafe_qos_containers.xml (derived)"))
    # The image uses it, and the compose files select the discovery transport.
    df = read(os.path.join(repo, "docker/Dockerfile"))
    st = read(os.path.join(repo, "docker/stage.sh"))
    if "NAVSAFE_QOS_FILE=/opt/navsafe/configs/qos/navsafe_qos_containers.xml" not in df:
        p.add("docker/Dockerfile", "NAVSAFE_QOS_FILE must point at configs/qos/navsafe_qos_containers.xml")
    if "qos-udp-only.awk" not in st or "navsafe_qos_containers.xml" not in st:
        p.add("docker/stage.sh", "must derive configs/qos/navsafe_qos_containers.xml with qos-udp-only.awk")
    if yaml is not None:
        for f in compose_files(repo):
            doc = yaml.safe_load(read(f))
            for anchor_or_svc in list((doc.get("services") or {}).items()):
                name, svc = anchor_or_svc
                if not uses_navsafe_image(svc):
                    continue
                env = env_dict(svc.get("environment"))
                # The secured demo uses simple discovery over UDP: a
                # Discovery Server would need an identity of its own
                # (docs/security.md §7); every service there is secured.
                if os.path.basename(f) == "compose.secure.yml":
                    if env.get("NAVSAFE_TRANSPORT") != "udp":
                        p.add(os.path.relpath(f, repo), f"service {name}: NAVSAFE_TRANSPORT must be udp")
                    if not env.get("NAVSAFE_SECURITY"):
                        p.add(os.path.relpath(f, repo), f"service {name}: NAVSAFE_SECURITY unset")
                    continue
                if env.get("NAVSAFE_TRANSPORT") != "discovery":
                    p.add(os.path.relpath(f, repo), f"service {name}: NAVSAFE_TRANSPORT must be discovery")
                if not env.get("NAVSAFE_DISCOVERY_HOST") and not env.get("NAVSAFE_DISCOVERY_SERVER"):
                    p.add(os.path.relpath(f, repo), f"service {name}: no discovery server address")
    return p


# --------------------------------------------------------------- selftest --

def selftest(repo, exe):
    """Each broken input must be caught by the check it targets."""
    failures = []
    exes = cmake_executables(repo)
    dockerfile_text = read(os.path.join(repo, "docker/Dockerfile"))
    variables = navsafe_variables_read(repo) | {"NAVSAFE_TRANSPORT"}
    good_svc = {"image": "navsafe:0.1.0", "build": {"context": repo, "dockerfile": "docker/Dockerfile"},
                "command": ["navsafe-server", "--config", "/opt/navsafe/configs/docker/server-planner.pbtxt"]}

    def refs(services, volumes=None):
        cfg = {"services": services, "volumes": volumes or {}}
        return check_service_references(repo, "selftest", cfg, exes, dockerfile_text, variables)

    def expect(name, problems, needle):
        if not any(needle in item for item in problems.items):
            failures.append(f"selftest {name}: expected a problem mentioning '{needle}', got {problems.items}")

    def expect_clean(name, problems):
        if problems:
            failures.append(f"selftest {name}: expected no problem, got {problems.items}")

    expect_clean("good service", refs({"s": good_svc}))
    expect("untagged image", refs({"s": {"image": "prom/prometheus"}}), "not pinned")
    expect("latest image", refs({"s": {"image": "grafana/grafana:latest"}}), "latest")
    expect("missing context", refs({"s": dict(good_svc, build={"context": "/nonexistent/ctx"})}), "build context")
    expect("missing bind source",
           refs({"s": {"image": "prom/prometheus:v2.42.0",
                       "volumes": [{"type": "bind", "source": "/nonexistent/prometheus.yml",
                                    "target": "/etc/prometheus/prometheus.yml"}]}}),
           "bind-mount source")
    expect("undeclared volume",
           refs({"s": dict(good_svc, volumes=[{"type": "volume", "source": "nope", "target": "/x"}])}),
           "not declared")
    expect("missing config path",
           refs({"s": dict(good_svc, command=["navsafe-server", "--config",
                                              "/opt/navsafe/configs/docker/nope.pbtxt"])}),
           "does not exist")
    expect("missing policy",
           refs({"s": dict(good_svc, command=["navsafe-server", "--config",
                                              "/opt/navsafe/policies/nope/nope.pb"])}),
           "does not exist")
    expect("unknown program", refs({"s": dict(good_svc, command=["navsafe-nope", "--x"])}), "navsafe-nope")
    expect("unknown program in sh -c",
           refs({"s": dict(good_svc, command=["sh", "-c", "set --; exec navsafe-nope --x"])}),
           "no known program")
    expect("unread variable",
           refs({"s": dict(good_svc, environment={"NAVSAFE_NOPE_VAR": "1"})}), "NAVSAFE_NOPE_VAR")
    cli = check_cli_config(repo, "selftest", {"services": {"s": dict(
        good_svc, command=["navsafe-server", "--no-such-flag-xyz", "1"])}}, exes)
    expect("unknown flag", cli, "--no-such-flag-xyz")
    cli_ok = check_cli_config(repo, "selftest", {"services": {"s": good_svc}}, exes)
    expect_clean("known flag", cli_ok)
    # A dashboard panel with an unknown metric, a wrong uid, an overlap.
    metrics, source_text = exported_metrics(repo)
    bad_dash = {"uid": "x", "title": "x", "schemaVersion": 38, "panels": [
        {"title": "a", "type": "stat", "gridPos": {"x": 0, "y": 0, "w": 12, "h": 4},
         "targets": [{"datasource": {"uid": "other"}, "expr": "navsafe_eval_nope_total"}]},
        {"title": "b", "type": "stat", "gridPos": {"x": 6, "y": 0, "w": 12, "h": 4},
         "targets": [{"datasource": {"uid": "u"}, "expr": "navsafe_eval_success_rate"}]}]}
    d = check_dashboard(bad_dash, "selftest", metrics | {"navsafe_eval_success_rate"}, source_text, {"u"})
    expect("unknown metric", d, "navsafe_eval_nope_total")
    expect("wrong datasource", d, "data source uid 'other'")
    expect("overlap", d, "overlap")
    # SHM left in the discovery participant, and a changed endpoint QoS.
    src = read(os.path.join(repo, "configs/qos/navsafe_qos.xml"))
    expect("shm kept", check_qos_text(src, src, "selftest"), "still uses shared memory")
    r = subprocess.run(["awk", "-f", os.path.join(repo, "docker/qos-udp-only.awk"),
                        os.path.join(repo, "configs/qos/navsafe_qos.xml")], capture_output=True, text=True)
    tampered = r.stdout.replace("<depth>8</depth>", "<depth>9</depth>", 1)
    expect("endpoint drift", check_qos_text(src, tampered, "selftest"), "differs")
    expect_clean("derived qos", check_qos_text(src, r.stdout, "selftest"))
    # docker-compose rejects a malformed file.
    with tempfile.TemporaryDirectory() as tmp:
        bad = os.path.join(tmp, "compose.bad.yml")
        with open(bad, "w") as f:
            f.write('version: "2.4"\nservices:\n  s:\n    image: x:1\n    ports: "not-a-list"\n')
        rc, _, _ = run_compose(exe, [bad], quiet=True)
        if rc == 0:
            failures.append("selftest compose: docker-compose accepted a malformed file")
    return failures


# ------------------------------------------------------------------- main --

def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repo", required=True)
    ap.add_argument("--docker-compose", default="docker-compose")
    ap.add_argument("--check-pbtxt")
    ap.add_argument("--descriptor-set")
    ap.add_argument("group", choices=["compose", "references", "cli", "monitoring", "qos", "selftest"])
    a = ap.parse_args()
    repo = os.path.abspath(a.repo)
    if yaml is None and a.group in ("references", "cli", "monitoring", "selftest"):
        print("python3: PyYAML is missing (apt-get install python3-yaml)")
        return 1
    if a.group == "compose":
        problems = check_compose(repo, a.docker_compose).items
    elif a.group == "references":
        problems = check_references(repo, a.docker_compose, a.check_pbtxt, a.descriptor_set).items
    elif a.group == "cli":
        problems = check_cli(repo, a.docker_compose).items
    elif a.group == "monitoring":
        problems = check_monitoring(repo).items
    elif a.group == "qos":
        problems = check_qos(repo).items
    else:
        problems = selftest(repo, a.docker_compose)
    for line in problems:
        print(line)
    if problems:
        print(f"{len(problems)} problem(s) in group '{a.group}'")
        return 1
    print(f"group '{a.group}': ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())
