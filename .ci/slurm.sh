#!/usr/bin/env bash
# Sweeps on a cluster, tested on a real Slurm (issue 16):
#  1. installs slurm-wlm and munge (Debian packages), creates a munge key, starts munged,
#     slurmctld and slurmd on localhost with a generated one-node slurm.conf (all in a temp
#     directory; no systemd, no cgroups: proctrack/linuxproc, task/none);
#  2. `pmsm sweep plan fig3-robust --runs 200 --shards 4 --emit slurm` and submits the
#     script it wrote, unchanged (the array of 4 shards, the merge as a dependent job);
#  3. waits (bounded) for both jobs, and checks runs.csv, summary.json, summary.md and
#     sweep.html byte for byte against the unsharded run;
#  4. validates the Kubernetes manifests `pmsm sweep plan --emit k8s` writes (built-in spec
#     and spec file) against the Kubernetes API schemas (PyPI kubernetes-validate, strict:
#     unknown fields are errors) and checks the Indexed Job's rules the schema cannot.
# Stops the daemons it started (trap). If Slurm cannot be installed or run, it fails loudly.
# Usage: .ci/slurm.sh   (env: SLURM_WAIT seconds to wait for the jobs, default 300)
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$(pwd)
t_start=$(date +%s)

die() {
  echo "!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!" >&2
  echo "!!! .ci/slurm.sh FAILED: $*" >&2
  echo "!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!" >&2
  exit 1
}

echo "== install slurm-wlm, munge, python3-venv (apt-get)"
if ! command -v slurmctld > /dev/null || ! command -v munged > /dev/null \
  || ! python3 -m venv --help > /dev/null 2>&1; then
  apt-get update -qq || die "apt-get update failed"
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge python3-venv > /dev/null \
    || die "cannot install slurm-wlm/munge/python3-venv: Slurm is NOT tested"
fi
for tool in munged slurmctld slurmd sbatch squeue sinfo scontrol; do
  command -v "$tool" > /dev/null || die "$tool missing after installing slurm-wlm and munge"
done
echo "$(slurmctld -V), $(munged -V 2>&1 | head -n 1)"

echo "== build pmsm (release)"
cargo build --release --quiet --locked -p pmsm
pmsm="$repo/target/release/pmsm"

work=$(mktemp -d /tmp/pmsm-slurm.XXXXXX)
chmod 755 "$work"
pids=()
cleanup() {
  for pidfile in "${pids[@]}"; do
    if [ -s "$pidfile" ]; then kill "$(cat "$pidfile")" 2> /dev/null || true; fi
  done
  sleep 1
  rm -rf "$work"
}
trap cleanup EXIT

echo "== munge: key and daemon in $work/munge"
mkdir -p "$work/munge" "$work/log" "$work/run" "$work/spool/ctld" "$work/spool/d"
chmod 700 "$work/munge"
dd if=/dev/urandom of="$work/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$work/munge/munge.key"
sock="$work/munge/munge.sock"
pids+=("$work/run/munged.pid")
munged --force --socket="$sock" --key-file="$work/munge/munge.key" \
  --log-file="$work/log/munged.log" --pid-file="$work/run/munged.pid" \
  --seed-file="$work/munge/seed" || die "munged did not start: $(tail -n 5 "$work/log/munged.log")"
sleep 1
munge -S "$sock" -n | unmunge -S "$sock" > /dev/null || die "munge cannot encode/decode a credential"

echo "== slurm: one node, generated slurm.conf"
host=$(hostname -s)
cpus=$(nproc)
conf="$work/slurm.conf"
cat > "$conf" << EOF
ClusterName=pmsmci
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$sock
StateSaveLocation=$work/spool/ctld
SlurmdSpoolDir=$work/spool/d
SlurmctldPidFile=$work/run/slurmctld.pid
SlurmdPidFile=$work/run/slurmd.pid
SlurmctldLogFile=$work/log/slurmctld.log
SlurmdLogFile=$work/log/slurmd.log
SlurmctldPort=16817
SlurmdPort=16818
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SwitchType=switch/none
MpiDefault=none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=1000 State=UNKNOWN
PartitionName=ci Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$conf"
pids+=("$work/run/slurmd.pid" "$work/run/slurmctld.pid")
slurmctld -f "$conf" || die "slurmctld did not start: $(tail -n 5 "$work/log/slurmctld.log")"
slurmd -f "$conf" -N "$host" || die "slurmd did not start: $(tail -n 5 "$work/log/slurmd.log")"
ready=0
for _ in $(seq 1 30); do
  if sinfo -h -o '%T' 2> /dev/null | grep -qx idle; then ready=1; break; fi
  sleep 1
done
[ "$ready" = 1 ] || die "the node never became idle: $(sinfo 2>&1); $(tail -n 5 "$work/log/slurmctld.log")"
sinfo

echo "== pmsm sweep plan fig3-robust --runs 200 --shards 4 --emit slurm, submitted unchanged"
sweep="$work/sweep"
"$pmsm" sweep plan fig3-robust --runs 200 --shards 4 --emit slurm --out "$sweep"
t_submit=$(date +%s)
submitted=$(sh "$sweep/submit.sh") || die "submit.sh failed"
echo "$submitted"
array=$(echo "$submitted" | sed -n 's/^array job \([0-9]*\) .*/\1/p')
merge=$(echo "$submitted" | sed -n 's/.*merge job \([0-9]*\) .*/\1/p')
[ -n "$array" ] && [ -n "$merge" ] || die "cannot read the job ids from: $submitted"
wait_s=${SLURM_WAIT:-300}
while squeue -h -j "$array,$merge" 2> /dev/null | grep -q .; do
  [ $(($(date +%s) - t_submit)) -lt "$wait_s" ] \
    || die "jobs not finished after $wait_s s: $(squeue 2>&1)"
  sleep 1
done
echo "array + merge finished in $(($(date +%s) - t_submit)) s"
for k in 0 1 2 3; do
  echo "-- logs/shard-$k.out:"; cat "$sweep/logs/shard-$k.out" || true
done
echo "-- logs/merge.out (last lines):"; tail -n 12 "$sweep/logs/merge.out" || true
[ -s "$sweep/summary.json" ] || die "the merge job wrote no summary.json (see the logs above)"
for k in 1 2 3 4; do
  [ -s "$sweep/shard-$k-of-4/sweep.json" ] || die "shard $k/4 has no manifest"
done

echo "== unsharded run, byte-for-byte comparison"
"$pmsm" sweep fig3-robust --runs 200 --out "$work/whole" > /dev/null 2>&1
for f in runs.csv summary.json summary.md sweep.html; do
  cmp "$work/whole/$f" "$sweep/$f" || die "$f of the Slurm sweep differs from the unsharded run"
done
echo "runs.csv ($(($(wc -l < "$sweep/runs.csv") - 1)) rows), summary.json, summary.md, sweep.html: identical"

echo "== Kubernetes manifests against the API schemas (kubernetes-validate, strict)"
venv="$repo/.ci/.venv"
[ -x "$venv/bin/python" ] || python3 -m venv "$venv" || die "cannot create $venv"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check kubernetes-validate==1.37.0 \
  || die "cannot install kubernetes-validate from PyPI: the manifest is NOT validated"
"$pmsm" sweep plan fig3-robust --shards 4 --emit k8s --image registry.example/pmsm:1 \
  --out "$work/k8s-builtin" > /dev/null
"$pmsm" scenario show fig3-robust > "$work/my-sweep.toml"
"$pmsm" sweep plan "$work/my-sweep.toml" --runs 200 --shards 8 --emit k8s \
  --image registry.example/pmsm:1 --out "$work/k8s-file" > /dev/null
for m in "$work/k8s-builtin/sweep-k8s.yaml" "$work/k8s-file/sweep-k8s.yaml"; do
  for v in 1.29.0 1.37.0; do
    "$venv/bin/kubernetes-validate" --strict --quiet -k "$v" "$m" \
      || die "$m does not validate against Kubernetes $v"
  done
  "$venv/bin/python" - "$m" "$work/my-sweep.toml" << 'EOF' || die "$m breaks a Job rule"
# Rules of batch/v1 Job the schema does not encode, and consistency of the four objects.
import sys, yaml
docs = list(yaml.safe_load_all(open(sys.argv[1])))
kinds = {d["kind"]: d for d in docs if d["kind"] != "Job"}
jobs = [d for d in docs if d["kind"] == "Job"]
assert len(jobs) == 2, "two Jobs: the shards and the merge"
shards, merge = jobs
s = shards["spec"]
assert s["completionMode"] == "Indexed"
assert s["completions"] >= 1 and 1 <= s["parallelism"] <= s["completions"]
pod = s["template"]["spec"]
# backoffLimitPerIndex requires completionMode Indexed and restartPolicy Never.
assert "backoffLimitPerIndex" not in s or pod["restartPolicy"] == "Never"
cmd = pod["containers"][0]["command"]
assert cmd[cmd.index("--shards") + 1] == str(s["completions"]), "--shards = completions"
assert cmd[cmd.index("--shard") + 1] == "auto"
out = cmd[cmd.index("--out") + 1]
mcmd = merge["spec"]["template"]["spec"]["containers"][0]["command"]
assert mcmd[:4] == ["pmsm", "sweep", "merge", out] and "--wait" in mcmd, mcmd
for job in jobs:
    p = job["spec"]["template"]["spec"]
    assert p["restartPolicy"] in ("Never", "OnFailure")
    vols = {v["name"]: v for v in p["volumes"]}
    for mnt in p["containers"][0]["volumeMounts"]:
        assert mnt["name"] in vols, mnt
    claim = vols["data"]["persistentVolumeClaim"]["claimName"]
    assert claim == kinds["PersistentVolumeClaim"]["metadata"]["name"]
    assert out.startswith(next(m["mountPath"] for m in p["containers"][0]["volumeMounts"] if m["name"] == "data"))
    if "ConfigMap" in kinds:
        assert vols["spec"]["configMap"]["name"] == kinds["ConfigMap"]["metadata"]["name"]
if "ConfigMap" in kinds:
    # The spec travels byte for byte (its fingerprint is part of every shard's manifest).
    assert kinds["ConfigMap"]["data"]["spec.toml"] == open(sys.argv[2]).read()
    assert cmd[2] == "/etc/pmsm-sweep/spec.toml"
print(f"{sys.argv[1]}: {len(docs)} objects, Indexed Job of {s['completions']} and its merge: consistent")
EOF
done

echo "== .ci/slurm.sh passed in $(($(date +%s) - t_start)) s"
