//! Job files for cluster schedulers (`bikeloop sweep ... --emit slurm|k8s --shards N`):
//! [`slurm_script`] and [`kubernetes_script`] turn a [`JobSpec`] into a bash script that
//! submits N shard tasks and a merge that runs once they all succeeded.
//!
//! - Slurm: a job array `--array=0-(N-1)`, each task `bikeloop sweep ... --shard auto`
//!   (K and N from `SLURM_ARRAY_TASK_*`), and a merge job with `--dependency=afterok:<array>`
//!   and `--kill-on-invalid-dep=yes` (a failed task cancels the merge instead of leaving it
//!   pending forever).
//! - Kubernetes: an Indexed Job (`completionMode: Indexed`, K from `JOB_COMPLETION_INDEX`,
//!   N from `--shards`) whose pods mount one ReadWriteMany PersistentVolumeClaim at the
//!   sweep's folder, a wait until the Job is `Complete`, then a merge Job on the same claim.
//!
//! Both assume a filesystem every task sees at the same path (the sweep's folder; for Slurm
//! the binary too). A scenario file is copied into the job files (Slurm: into the sweep's
//! folder at submission; Kubernetes: a ConfigMap), so later edits of the file do not reach
//! shards that start later. Text only; the shell gathers the paths and prints the result.

use super::SweepError;

/// What the job files run.
#[derive(Debug, Clone, PartialEq)]
pub struct JobSpec {
    /// The scenario's name (in job names).
    pub scenario_name: String,
    /// The sweep's fingerprint (its first 8 digits make job names unique per sweep).
    pub fingerprint: String,
    /// The bikeloop binary as the tasks see it (Slurm); the image's `bikeloop` on Kubernetes.
    pub bikeloop: String,
    /// The sweep's folder as the tasks see it (absolute): shards write `shard-K-of-N/` in
    /// it, the merge writes `sweep.csv` there.
    pub out_dir: String,
    /// N.
    pub shards: usize,
    /// CPUs per task (`--jobs` of each shard).
    pub jobs: usize,
    /// Runs in the grid (for the comments).
    pub runs: usize,
    /// The sweep's own flags, as arguments (`--set`, `--seeds`, `--multi-process`, ...).
    pub flags: Vec<String>,
    /// The scenario file's text, when the sweep is not of the built-in seed scenario.
    pub scenario_toml: Option<String>,
}

/// The heredoc delimiter around the scenario's text.
const SCENARIO_END: &str = "BIKELOOP_SCENARIO";
/// The heredoc delimiter around job scripts and manifests.
const JOB_END: &str = "BIKELOOP_JOB";

/// The Slurm submission script.
pub fn slurm_script(spec: &JobSpec) -> Result<String, SweepError> {
    check_spec(spec)?;
    let out = shell_quote(&spec.out_dir);
    let name = job_name(spec);
    let last = spec.shards - 1;
    let mut text = format!(
        "#!/bin/bash\n\
         # bikeloop sweep `{scenario}` on Slurm: {runs} runs in {n} shards. A job array of {n}\n\
         # tasks ({jobs} CPU each) runs one shard each (`--shard auto`: K and N from\n\
         # SLURM_ARRAY_TASK_*), then a merge job, which starts when every task succeeded\n\
         # (--dependency=afterok) and is cancelled when one failed (--kill-on-invalid-dep),\n\
         # writes sweep.csv, sweep.json and the plot into\n\
         #   {out_dir}\n\
         # Assumes a filesystem that every node mounts at the same path for that folder and\n\
         # for {bikeloop}.\n\
         # Submit: bash THIS_FILE. Your site's sbatch options (partition, account, time limit)\n\
         # come from SBATCH_* variables, e.g. SBATCH_PARTITION=long SBATCH_TIMELIMIT=2:00:00.\n\
         # A task that fails, times out or is preempted keeps its finished runs: submit the\n\
         # array again (or the failed tasks: sbatch --array=K ...) and it does only the rest;\n\
         # then run the merge line at the end by hand.\n\
         set -euo pipefail\n\
         out={out}\n\
         mkdir -p \"$out/logs\"\n",
        scenario = spec.scenario_name,
        runs = spec.runs,
        n = spec.shards,
        jobs = spec.jobs,
        out_dir = spec.out_dir,
        bikeloop = spec.bikeloop,
    );
    if let Some(toml) = &spec.scenario_toml {
        text.push_str(&format!(
            "# The scenario, frozen at submission: every shard reads this copy.\n\
             cat > \"$out/scenario.toml.new\" <<'{SCENARIO_END}'\n{toml}{newline}{SCENARIO_END}\n\
             if [ -e \"$out/scenario.toml\" ] && ! cmp -s \"$out/scenario.toml\" \"$out/scenario.toml.new\"; then\n\
             \x20   rm -f \"$out/scenario.toml.new\"\n\
             \x20   echo \"$out/scenario.toml holds another sweep's scenario: use another --out, or remove it\" >&2\n\
             \x20   exit 2\n\
             fi\n\
             mv \"$out/scenario.toml.new\" \"$out/scenario.toml\"\n",
            newline = if toml.ends_with('\n') { "" } else { "\n" },
        ));
    }
    let scenario = spec
        .scenario_toml
        .as_ref()
        .map(|_| format!("{}/scenario.toml", spec.out_dir));
    // Slurm tells each task the array's size (`--shard auto` reads it): no `--shards`.
    let shard_command = shard_command(spec, &spec.bikeloop, scenario, None);
    let merge_command = format!(
        "{} sweep merge {out}/shard-*-of-{n} --out {out}",
        shell_quote(&spec.bikeloop),
        n = spec.shards
    );
    text.push_str(&format!(
        "array_job=$(sbatch --parsable --job-name={name} --array=0-{last} \\\n\
         \x20   --cpus-per-task={jobs} --output=\"$out/logs/shard-%a.out\" <<'{JOB_END}'\n\
         #!/bin/bash\n\
         exec {shard}\n\
         {JOB_END}\n\
         )\n\
         array_job=${{array_job%%;*}} # --parsable prints id;cluster on multi-cluster sites\n\
         merge_job=$(sbatch --parsable --job-name={name}-merge \\\n\
         \x20   --dependency=afterok:\"$array_job\" --kill-on-invalid-dep=yes \\\n\
         \x20   --output=\"$out/logs/merge.out\" <<'{JOB_END}'\n\
         #!/bin/bash\n\
         exec {merge_command}\n\
         {JOB_END}\n\
         )\n\
         merge_job=${{merge_job%%;*}}\n\
         echo \"array job $array_job: {n} shards of the {runs} runs, logs in $out/logs\"\n\
         echo \"merge job $merge_job: writes $out/sweep.csv when every shard succeeded\"\n",
        jobs = spec.jobs,
        shard = shell_words(&shard_command),
        n = spec.shards,
        runs = spec.runs,
    ));
    Ok(text)
}

/// The command every shard runs: `BIKELOOP sweep [SCENARIO] FLAGS --jobs J --shard auto
/// [--shards N] --out DIR`, one word per element.
fn shard_command(
    spec: &JobSpec,
    bikeloop: &str,
    scenario: Option<String>,
    shards: Option<usize>,
) -> Vec<String> {
    let mut command = vec![bikeloop.to_owned(), "sweep".to_owned()];
    command.extend(scenario);
    command.extend(spec.flags.iter().cloned());
    command.extend(["--jobs".to_owned(), spec.jobs.to_string()]);
    command.extend(["--shard".to_owned(), "auto".to_owned()]);
    if let Some(n) = shards {
        command.extend(["--shards".to_owned(), n.to_string()]);
    }
    command.extend(["--out".to_owned(), spec.out_dir.clone()]);
    command
}

/// The Kubernetes script: the Indexed Job's manifest, the wait, and the merge Job.
pub fn kubernetes_script(spec: &JobSpec) -> Result<String, SweepError> {
    check_spec(spec)?;
    let name = job_name(spec);
    let n = spec.shards;
    let scenario = spec
        .scenario_toml
        .as_ref()
        .map(|_| "/etc/bikeloop/scenario.toml".to_owned());
    let shard_command = shard_command(spec, "bikeloop", scenario, Some(n));
    let merge_command = [
        "sh".to_owned(),
        "-c".to_owned(),
        format!(
            "exec bikeloop sweep merge {out}/shard-*-of-{n} --out {out}",
            out = shell_quote(&spec.out_dir)
        ),
    ];
    let mut config_map = String::new();
    let config_map_name = format!("{name}-scenario");
    if let Some(toml) = &spec.scenario_toml {
        let indented: String = toml.lines().map(|line| format!("    {line}\n")).collect();
        config_map = format!(
            "apiVersion: v1\n\
             kind: ConfigMap\n\
             metadata:\n\
             \x20 name: {config_map_name}\n\
             data:\n\
             \x20 scenario.toml: |2\n{indented}---\n"
        );
    }
    let shards_manifest = config_map
        + &job_manifest(&JobManifest {
            name: &name,
            indexed: Some(n),
            backoff: 2 * n,
            container: "shard",
            command: &shard_command,
            cpus: Some(spec.jobs),
            out_dir: &spec.out_dir,
            config_map: spec
                .scenario_toml
                .as_ref()
                .map(|_| config_map_name.as_str()),
        });
    let merge_manifest = job_manifest(&JobManifest {
        name: &format!("{name}-merge"),
        indexed: None,
        backoff: 2,
        container: "merge",
        command: &merge_command,
        cpus: None,
        out_dir: &spec.out_dir,
        config_map: None,
    });
    let fill = |manifest: &str| {
        heredoc_escape(manifest)
            .replace("@IMAGE@", "${IMAGE}")
            .replace("@CLAIM@", "${CLAIM}")
    };
    Ok(format!(
        "#!/bin/bash\n\
         # bikeloop sweep `{scenario}` on Kubernetes: {runs} runs in {n} shards. An Indexed Job\n\
         # of {n} completions runs one shard per pod (`--shard auto --shards {n}`: K from\n\
         # JOB_COMPLETION_INDEX); once the Job is Complete, a second Job merges the shards\n\
         # into sweep.csv, sweep.json and the plot in {out_dir}.\n\
         # Assumes a ReadWriteMany PersistentVolumeClaim (CLAIM) that every pod mounts at\n\
         # that path, and an image (IMAGE) with bikeloop on its PATH.\n\
         # A pod that fails is retried (backoffLimit) and its retry does only the runs not done.\n\
         # To start again after the Job failed: kubectl delete job {name}, then this file again.\n\
         # Apply: IMAGE=registry/bikeloop:tag CLAIM=my-claim bash THIS_FILE\n\
         set -euo pipefail\n\
         IMAGE=${{IMAGE:-bikeloop:latest}}\n\
         CLAIM=${{CLAIM:-bikeloop-sweeps}}\n\
         kubectl apply -f - <<{JOB_END}\n{shards}{JOB_END}\n\
         echo \"job/{name}: {n} shards; waiting for it to complete\"\n\
         while :; do\n\
         \x20   state=$(kubectl get job {name} -o 'jsonpath={{.status.conditions[?(@.status==\"True\")].type}}')\n\
         \x20   case \" $state \" in\n\
         \x20       *\" Complete \"*) break ;;\n\
         \x20       *\" Failed \"*) echo \"job/{name} failed: kubectl describe job {name}\" >&2; exit 1 ;;\n\
         \x20   esac\n\
         \x20   sleep 10\n\
         done\n\
         kubectl apply -f - <<{JOB_END}\n{merge}{JOB_END}\n\
         echo \"job/{name}-merge: writes {out_dir}/sweep.csv\"\n",
        scenario = spec.scenario_name,
        runs = spec.runs,
        out_dir = spec.out_dir,
        shards = fill(&shards_manifest),
        merge = fill(&merge_manifest),
    ))
}

/// One Kubernetes Job: a container running `command`, the sweep's claim mounted at the
/// sweep's folder (and a scenario ConfigMap at `/etc/bikeloop`).
struct JobManifest<'a> {
    name: &'a str,
    /// `Some(N)`: an Indexed Job of N completions, all at once.
    indexed: Option<usize>,
    backoff: usize,
    container: &'a str,
    command: &'a [String],
    /// CPUs the container requests.
    cpus: Option<usize>,
    out_dir: &'a str,
    /// The scenario's ConfigMap.
    config_map: Option<&'a str>,
}

fn job_manifest(job: &JobManifest) -> String {
    let mut text = format!(
        "apiVersion: batch/v1\n\
         kind: Job\n\
         metadata:\n\
         \x20 name: {}\n\
         spec:\n",
        job.name
    );
    if let Some(n) = job.indexed {
        text.push_str(&format!(
            "  completionMode: Indexed\n  completions: {n}\n  parallelism: {n}\n"
        ));
    }
    text.push_str(&format!(
        "  backoffLimit: {}\n\
         \x20 template:\n\
         \x20   spec:\n\
         \x20     restartPolicy: Never\n\
         \x20     containers:\n\
         \x20       - name: {}\n\
         \x20         image: @IMAGE@\n\
         \x20         command: {}\n",
        job.backoff,
        job.container,
        json_list(job.command)
    ));
    if let Some(cpus) = job.cpus {
        text.push_str(&format!(
            "          resources:\n            requests:\n              cpu: \"{cpus}\"\n"
        ));
    }
    text.push_str(&format!(
        "          volumeMounts:\n            - name: sweep\n              mountPath: {}\n",
        json_string(job.out_dir)
    ));
    if job.config_map.is_some() {
        text.push_str(
            "            - name: scenario\n              mountPath: /etc/bikeloop\n              readOnly: true\n",
        );
    }
    text.push_str(
        "      volumes:\n        - name: sweep\n          persistentVolumeClaim:\n            claimName: @CLAIM@\n",
    );
    if let Some(config_map) = job.config_map {
        text.push_str(&format!(
            "        - name: scenario\n          configMap:\n            name: {config_map}\n"
        ));
    }
    text
}

fn check_spec(spec: &JobSpec) -> Result<(), SweepError> {
    let error = |message: String| SweepError::Emit { message };
    if spec.shards == 0 {
        return Err(error("--shards must be at least 1".to_owned()));
    }
    if !spec.out_dir.starts_with('/') {
        return Err(error(format!(
            "the sweep's folder {} must be an absolute path (the tasks run elsewhere)",
            spec.out_dir
        )));
    }
    if let Some(toml) = &spec.scenario_toml
        && toml
            .lines()
            .any(|line| line == SCENARIO_END || line == JOB_END)
    {
        return Err(error(format!(
            "the scenario has a line `{SCENARIO_END}` or `{JOB_END}`, which ends the job \
             file's copy of it: remove that line"
        )));
    }
    Ok(())
}

/// `bikeloop-<scenario>-<8 digits of the fingerprint>`: a DNS-1123 name (lowercase letters,
/// digits, `-`; at most 63 characters), unique per sweep.
fn job_name(spec: &JobSpec) -> String {
    let mut scenario: String = spec
        .scenario_name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '-'
            }
        })
        .take(32)
        .collect();
    scenario = scenario.trim_matches('-').to_owned();
    if scenario.is_empty() {
        scenario = "sweep".to_owned();
    }
    let digits: String = spec.fingerprint.chars().take(8).collect();
    format!("bikeloop-{scenario}-{digits}")
}

/// `word` as one shell word (single-quoted unless it is plainly safe).
pub fn shell_quote(word: &str) -> String {
    let plain = !word.is_empty()
        && word
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "_-./=:,+@%".contains(c));
    if plain {
        word.to_owned()
    } else {
        format!("'{}'", word.replace('\'', "'\\''"))
    }
}

/// `words` as a shell command line.
fn shell_words(words: &[String]) -> String {
    join_each(words, shell_quote, " ")
}

fn json_string(text: &str) -> String {
    serde_json::Value::String(text.to_owned()).to_string()
}

/// A YAML flow sequence of JSON strings (valid YAML).
fn json_list(words: &[String]) -> String {
    format!("[{}]", join_each(words, json_string, ", "))
}

fn join_each(words: &[String], each: fn(&str) -> String, separator: &str) -> String {
    words
        .iter()
        .map(|word| each(word))
        .collect::<Vec<_>>()
        .join(separator)
}

/// Text for an unquoted heredoc: `\`, `$` and backquotes kept literal.
fn heredoc_escape(text: &str) -> String {
    text.replace('\\', "\\\\")
        .replace('$', "\\$")
        .replace('`', "\\`")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(scenario_toml: Option<&str>) -> JobSpec {
        JobSpec {
            scenario_name: "Seed Study".to_owned(),
            fingerprint: "3f0c9a1e5b7d2264".to_owned(),
            bikeloop: "/opt/bike loop/bikeloop".to_owned(),
            out_dir: "/shared/study".to_owned(),
            shards: 4,
            jobs: 2,
            runs: 40,
            flags: vec![
                "--set".to_owned(),
                "controller.law=carrot,nlgl".to_owned(),
                "--seeds".to_owned(),
                "0..20".to_owned(),
                "--plot-x".to_owned(),
                "it's $HOME".to_owned(),
            ],
            scenario_toml: scenario_toml.map(str::to_owned),
        }
    }

    fn assert_contains(text: &str, expected: &[&str]) {
        for part in expected {
            assert!(text.contains(part), "{part}\n---\n{text}");
        }
    }

    #[test]
    fn slurm_array_and_merge_after_it() {
        let text = slurm_script(&spec(Some("name = \"x\"\n[a]\nb = '$c'"))).expect("script");
        assert_contains(
            &text,
            &[
                "--array=0-3",
                "--cpus-per-task=2",
                "--dependency=afterok:\"$array_job\" --kill-on-invalid-dep=yes",
                "--job-name=bikeloop-seed-study-3f0c9a1e",
                "exec '/opt/bike loop/bikeloop' sweep /shared/study/scenario.toml --set \
             controller.law=carrot,nlgl --seeds 0..20 --plot-x 'it'\\''s $HOME' --jobs 2 \
             --shard auto --out /shared/study\n",
                "exec '/opt/bike loop/bikeloop' sweep merge /shared/study/shard-*-of-4 --out /shared/study\n",
                "<<'BIKELOOP_SCENARIO'\nname = \"x\"\n[a]\nb = '$c'\nBIKELOOP_SCENARIO\n",
            ],
        );
        let built_in = slurm_script(&spec(None)).expect("script");
        assert!(!built_in.contains("scenario.toml"), "{built_in}");
        let mut bad = spec(Some("a = 1\nBIKELOOP_JOB\n"));
        assert!(slurm_script(&bad).is_err());
        bad.scenario_toml = None;
        bad.out_dir = "relative".to_owned();
        assert!(slurm_script(&bad).is_err());
    }

    #[test]
    fn kubernetes_indexed_job_then_merge() {
        let text = kubernetes_script(&spec(Some("name = \"x\"\nb = '$c'\n"))).expect("script");
        assert_contains(
            &text,
            &[
                "completionMode: Indexed",
                "completions: 4",
                "name: bikeloop-seed-study-3f0c9a1e\n",
                "image: ${IMAGE}",
                "claimName: ${CLAIM}",
                "command: [\"bikeloop\", \"sweep\", \"/etc/bikeloop/scenario.toml\", \"--set\", \
             \"controller.law=carrot,nlgl\", \"--seeds\", \"0..20\", \"--plot-x\", \"it's \\$HOME\", \
             \"--jobs\", \"2\", \"--shard\", \"auto\", \"--shards\", \"4\", \"--out\", \"/shared/study\"]",
                "  scenario.toml: |2\n    name = \"x\"\n    b = '\\$c'\n---\n",
                "mountPath: \"/shared/study\"",
                "name: bikeloop-seed-study-3f0c9a1e-merge",
                "exec bikeloop sweep merge /shared/study/shard-*-of-4 --out /shared/study",
                "*\" Complete \"*) break",
            ],
        );
    }

    #[test]
    fn shell_quoting() {
        assert_eq!(shell_quote("controller.gain=1,2"), "controller.gain=1,2");
        assert_eq!(shell_quote("a b"), "'a b'");
        assert_eq!(shell_quote("it's"), "'it'\\''s'");
        assert_eq!(shell_quote(""), "''");
    }
}
