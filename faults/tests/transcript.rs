//! A transcript of the crate's observable behaviour for the 20 kinds it has (21 before `wheel-spin` was removed),
//! compared line for line with `tests/transcript.txt`: the catalogue's text, what a corpus of
//! SPECs and TOML tables parses to (or the error message), what validation says about each,
//! and fingerprints of what the sensor and bus stages do to streams of values, with their
//! counters.
//!
//! It pins behaviour across refactors of the kind table and the stages: a change that alters
//! a message, a default, a random draw or a counter shows up as a diff of the transcript.
//! The corpus names the 20 kinds explicitly and leaves out the list of known kinds in
//! messages, so adding a windowed kind does not change it (an instantaneous one changes the
//! "only kidnap and kill take a single time" messages, rightly). `BLESS=1 cargo test -p faults --test
//! transcript` rewrites the file (only for a deliberate change of behaviour).

use std::fmt::Write as _;

use estimator::{LandmarkObservation, Odometry};
use faults::{
    BusFaults, BusTopic, Delivery, FaultConfig, FaultEffects, FaultError, FaultSchedule, KindInfo,
    NominalNoise, ParamValue, ScenarioFacts, SensorFaults, parse_spec,
};

/// The kinds the transcript covers, in catalogue order.
const KINDS: [&str; 20] = [
    "patch",
    "ice",
    "grip-loss",
    "kidnap",
    "lidar-dropout",
    "range-bias",
    "bearing-bias",
    "noise-scale",
    "outliers",
    "landmark-missing",
    "ghost",
    "odometry-scale",
    "odometry-bias",
    "gyro-bias",
    "stuck",
    "latency",
    "drop",
    "delay",
    "kill",
    "hang",
];

/// Values tried for every parameter of every kind.
const VALUES: [&str; 27] = [
    "0",
    "-0",
    "1",
    "-1",
    "0.5",
    "1.5",
    "2",
    "-180",
    "180",
    "179.9",
    "1000",
    "1001",
    "NaN",
    "inf",
    "-inf",
    "1e-9",
    "1e400",
    "x",
    "lidar",
    "odometry",
    "rear",
    "estimate",
    "sim",
    "18446744073709551615",
    "18446744073709551616",
    " 3 ",
    "0x10",
];

const IDS: [usize; 6] = [1, 2, 3, 4, 5, 6];

#[test]
fn the_transcript_is_unchanged() {
    let mut out = String::new();
    catalogue_section(&mut out);
    spec_section(&mut out);
    toml_section(&mut out);
    sensor_section(&mut out);
    bus_section(&mut out);

    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/transcript.txt");
    if std::env::var_os("BLESS").is_some() {
        std::fs::write(path, &out).expect("write the transcript");
        return;
    }
    let expected = std::fs::read_to_string(path).expect("read tests/transcript.txt");
    for (line, (got, want)) in out.lines().zip(expected.lines()).enumerate() {
        assert_eq!(got, want, "transcript line {}", line + 1);
    }
    assert_eq!(
        out.lines().count(),
        expected.lines().count(),
        "transcript length"
    );
}

fn info(name: &str) -> &'static KindInfo {
    KindInfo::find(name).unwrap_or_else(|| panic!("{name} is not in the catalogue"))
}

fn catalogue_section(out: &mut String) {
    let _ = writeln!(out, "# catalogue");
    for name in KINDS {
        let _ = writeln!(out, "{:?}", info(name));
    }
    // In catalogue order (new kinds may stand between them).
    let positions: Vec<Option<usize>> = KINDS
        .iter()
        .map(|name| faults::catalogue().iter().position(|k| k.name == *name))
        .collect();
    let in_order = positions.windows(2).all(|pair| pair[0] < pair[1]);
    let _ = writeln!(out, "the 21 in catalogue order: {in_order}");
}

/// An error's message and its variant, with the list of known kinds left out.
fn error_text(error: &FaultError) -> String {
    match error {
        FaultError::UnknownKind { kind, .. } => format!("UnknownKind({kind})"),
        FaultError::MissingKind { .. } => "MissingKind".to_owned(),
        FaultError::Syntax { .. } => format!("Syntax: {error}"),
        FaultError::MissingParameter { .. } => format!("MissingParameter: {error}"),
        FaultError::UnknownParameter { .. } => format!("UnknownParameter: {error}"),
        FaultError::BadValue { .. } => format!("BadValue: {error}"),
        FaultError::Invalid { .. } => format!("Invalid: {error}"),
    }
}

fn facts(multi_process: bool, nominal: NominalNoise, landmark_ids: Vec<usize>) -> ScenarioFacts {
    ScenarioFacts {
        landmark_ids,
        time_limit_s: 100.0,
        multi_process,
        nominal,
    }
}

fn seed_nominal() -> NominalNoise {
    NominalNoise {
        range_std_m: 0.1,
        bearing_std_rad: 0.05,
        v_std_mps: 0.2,
        omega_std_radps: 0.3,
    }
}

fn describe_fault(fault: &FaultConfig) -> String {
    let types: String = fault
        .kind
        .params()
        .iter()
        .map(|(_, value)| match value {
            ParamValue::Number(_) => 'n',
            ParamValue::Count(_) => 'c',
            ParamValue::Word(_) => 'w',
        })
        .collect();
    let verdict = match fault.validate() {
        Err(error) => error_text(&error),
        // Checks of its own passed: what each scenario says.
        Ok(()) => [
            facts(true, seed_nominal(), IDS.to_vec()),
            facts(false, seed_nominal(), IDS.to_vec()),
            facts(true, NominalNoise::default(), vec![3, 3]),
        ]
        .iter()
        .map(
            |facts| match FaultSchedule::new(vec![*fault]).validate(facts) {
                Ok(()) => "ok".to_owned(),
                Err(error) => error_text(&error),
            },
        )
        .collect::<Vec<_>>()
        .join(" / "),
    };
    format!(
        "{fault} | {} {} {types} | {verdict}",
        fault.kind.group().name(),
        fault.kind.is_instantaneous(),
    )
}

fn parse_line(spec: &str) -> String {
    match parse_spec(spec) {
        Ok(fault) => format!("{spec:?} => {}", describe_fault(&fault)).replacen(
            &format!("{spec:?} => {spec} |"),
            &format!("{spec:?} => = |"),
            1,
        ),
        Err(error) => format!("{spec:?} => Err {}", error_text(&error)),
    }
}

fn spec_section(out: &mut String) {
    let _ = writeln!(out, "# specs");
    let mut corpus: Vec<String> = Vec::new();
    for name in KINDS {
        let kind = info(name);
        let window = if kind.instantaneous { "30" } else { "10..20" };
        corpus.push(kind.example_spec.to_owned());
        corpus.push(format!("{name}@{window}"));
        corpus.push(format!("{name}@30"));
        corpus.push(format!("{name}@10..20:bogus=1"));
        corpus.push(format!(
            "{}{}bogus=1,other=2",
            kind.example_spec,
            sep(kind.example_spec)
        ));
        let example = parse_spec(kind.example_spec).expect("example");
        let params = example.kind.params();
        for (param, _) in &params {
            // Without this parameter.
            let rest: Vec<String> = params
                .iter()
                .filter(|(n, _)| n != param)
                .map(|(n, v)| format!("{n}={v}"))
                .collect();
            corpus.push(with_params(name, window, &rest));
            for value in VALUES {
                let set: Vec<String> = params
                    .iter()
                    .map(|(n, v)| {
                        if n == param {
                            format!("{n}={value}")
                        } else {
                            format!("{n}={v}")
                        }
                    })
                    .collect();
                corpus.push(with_params(name, window, &set));
            }
        }
    }
    for spec in [
        "ice",
        "@1..2",
        "ice@",
        "ice@1..",
        "ice@30...40",
        "ice@1..2:mu",
        "ice@1..2:mu=",
        "ice@1..2:",
        "ice@1..2:mu=0.1,mu=0.2",
        "ice@1..2:end_s=3",
        "ice@1..2:kind=ice",
        "ice@1..2:start_s=3",
        "ice@30:mu=0.2",
        "earthquake@1..2",
        "ice@x..2",
        "ice@1..2..3",
        " outliers @ 1 .. 2 : max_range_m = 10 ",
        "ice@5..5",
        "ice@6..5",
        "ice@NaN..5",
        "ice@1..NaN",
        "ice@1..inf",
        "ice@-1..5",
        "ice@100..101",
        "ice@90..100.5",
        "ice@0..100",
        "kill@100:node=sim",
        "kill@99.9:node=sim",
        "kill@12..15:node=sim",
        "kill@12..12:node=sim",
        "kidnap@-0.5:dx_m=1",
        "kidnap@0:dx_m=1",
        "lidar-dropout@20.5..25",
        "drop@10..30:probability=0.25,topic=estimate",
        "ice@1e-9..123456.789",
        "ice@0.1..0.30000000000000004",
    ] {
        corpus.push(spec.to_owned());
    }
    for spec in &corpus {
        let _ = writeln!(out, "{}", parse_line(spec));
    }
}

fn sep(spec: &str) -> char {
    if spec.contains(':') { ',' } else { ':' }
}

fn with_params(name: &str, window: &str, params: &[String]) -> String {
    if params.is_empty() {
        format!("{name}@{window}")
    } else {
        format!("{name}@{window}:{}", params.join(","))
    }
}

#[derive(serde::Serialize, serde::Deserialize)]
struct Scenario {
    #[serde(default)]
    faults: FaultSchedule,
}

fn toml_section(out: &mut String) {
    let _ = writeln!(out, "# toml");
    // Every example through TOML and back.
    for name in KINDS {
        let fault = parse_spec(info(name).example_spec).expect("example");
        let doc = Scenario {
            faults: FaultSchedule::new(vec![fault]),
        };
        let text = toml::to_string(&doc).expect("serialise");
        let back: Result<Scenario, _> = toml::from_str(&text);
        let same = back.map(|b| b.faults == doc.faults);
        let _ = writeln!(out, "{text:?} => {same:?}");
    }
    let tables = [
        "kind = \"ice\"\nstart_s = 1\nend_s = 2\nmu = 0.2\nbogus = 1",
        "kind = \"lidar-dropout\"\nstart_s = 1\nend = 2",
        "kind = \"lidar-dropout\"\nstart_s = 1\nend_s = 2\nstop_s = 3",
        "kind = \"ice\"\nstart_s = 1\nend_s = 2\na = 1\nb = 2",
        "start_s = 1\nend_s = 2",
        "kind = \"earthquake\"\nstart_s = 1\nend_s = 2",
        "kind = 3\nstart_s = 1\nend_s = 2",
        "kind = \"ice\"\nend_s = 2",
        "kind = \"ice\"\nstart_s = 1",
        "kind = \"ice\"\nstart_s = \"1\"\nend_s = 2",
        "kind = \"ice\"\nstart_s = 1\nend_s = 2\nmu = \"0.2\"",
        "kind = \"ice\"\nstart_s = 1\nend_s = 2\nmu = true",
        "kind = \"ice\"\nstart_s = 1\nend_s = 2\nmu = [0.2]",
        "kind = \"ice\"\nstart_s = 1\nend_s = 2\nmu = { a = 1 }",
        "kind = \"ice\"\nstart_s = 1\nend_s = 2\nmu = 1",
        "kind = \"latency\"\nstart_s = 1\nend_s = 2\nsensor = \"lidar\"\nticks = 1.5",
        "kind = \"latency\"\nstart_s = 1\nend_s = 2\nsensor = \"lidar\"\nticks = \"3\"",
        "kind = \"latency\"\nstart_s = 1\nend_s = 2\nsensor = \"lidar\"\nticks = -3",
        "kind = \"landmark-missing\"\nstart_s = 1\nend_s = 2\nid = -2",
        "kind = \"landmark-missing\"\nstart_s = 1\nend_s = 2\nid = 9223372036854775807",
        "kind = \"stuck\"\nstart_s = 1\nend_s = 2\nsensor = 1",
        "kind = \"stuck\"\nstart_s = 1\nend_s = 2\nsensor = \" lidar \"",
        "kind = \"stuck\"\nstart_s = 1\nend_s = 2\nsensor = \"Lidar\"",
        "kind = \"kidnap\"\nstart_s = 30\ndy_m = 5",
        "kind = \"kidnap\"\nstart_s = 30\nend_s = 30\ndx_m = 5",
        "kind = \"kill\"\nstart_s = 12\nnode = \"estimator\"",
        "kind = \"grip-loss\"\nstart_s = 1\nend_s = 2\naxle = \"front\"\nscale = 1",
        "kind = \"patch\"\nstart_s = 1\nend_s = 2\nx_m = 3\ny_m = -4.0",
    ];
    for table in tables {
        let parsed: Result<Scenario, _> = toml::from_str(&format!("[[faults]]\n{table}\n"));
        let line = match parsed {
            Ok(doc) => doc
                .faults
                .faults
                .iter()
                .map(describe_fault)
                .collect::<Vec<_>>()
                .join(" ; "),
            // The known kinds listed in the message are left out (see the module doc).
            Err(error) => {
                let message = error.message().to_owned();
                match message.find("known kinds") {
                    Some(at) => format!("Err {}", &message[..at]),
                    None => format!("Err {message}"),
                }
            }
        };
        let _ = writeln!(out, "{table:?} => {line}");
    }
}

/// FNV-1a over 64-bit words.
#[derive(Clone, Copy)]
struct Fingerprint(u64);

impl Fingerprint {
    fn new() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }

    fn word(&mut self, word: u64) {
        for byte in word.to_le_bytes() {
            self.0 ^= u64::from(byte);
            self.0 = self.0.wrapping_mul(0x0100_0000_01b3);
        }
    }

    fn f64(&mut self, value: f64) {
        self.word(value.to_bits());
    }
}

fn time(tick: u64) -> f64 {
    tick as f64 / 50.0
}

fn full_scan(tick: u64, n: usize) -> Vec<LandmarkObservation> {
    IDS.iter()
        .take(n)
        .map(|&id| LandmarkObservation {
            landmark_id: id,
            range_m: 10.0 + id as f64 + tick as f64 * 1e-3,
            bearing_rad: 0.5 * id as f64 - 1.2 + tick as f64 * 1e-3,
        })
        .collect()
}

/// A scan every 5th tick, of 1 to 6 landmarks, now and then an empty one.
fn scan_at(tick: u64) -> Option<Vec<LandmarkObservation>> {
    if !tick.is_multiple_of(5) {
        return None;
    }
    let n = ((tick / 5) % 7) as usize;
    Some(full_scan(tick, n))
}

fn odometry_at(tick: u64) -> Odometry {
    Odometry {
        v_mps: 1.0 + tick as f64 * 1e-3,
        omega_radps: -0.5 + tick as f64 * 1e-4,
    }
}

fn sensor_section(out: &mut String) {
    let _ = writeln!(out, "# sensor stages");
    let schedules: &[&[&str]] = &[
        &["lidar-dropout@2..5"],
        &["range-bias@2..5:bias_m=0.5"],
        &["bearing-bias@2..5:bias_deg=170"],
        &["noise-scale@0..10:sensor=lidar,factor=3"],
        &["noise-scale@0..10:sensor=odometry,factor=2"],
        &["outliers@0..10:probability=0.3,max_range_m=20"],
        &["landmark-missing@1..8:id=2"],
        &["ghost@0..10:probability=0.5"],
        &["odometry-scale@2..5:scale=1.05"],
        &["odometry-bias@2..5:v_bias_mps=-0.1"],
        &["gyro-bias@2..5:bias_radps=0.02"],
        &["stuck@2..5:sensor=odometry"],
        &["stuck@2..5:sensor=lidar"],
        &["stuck@0..5:sensor=odometry"],
        &["stuck@0..5:sensor=lidar"],
        &["stuck@2.01..5:sensor=lidar"],
        &["latency@2..5:sensor=odometry,ticks=5"],
        &["latency@2..5:sensor=lidar,ticks=3"],
        &["latency@0..5:sensor=odometry,ticks=7"],
        &["latency@0..5:sensor=lidar,ticks=7"],
        &["latency@1..9:sensor=lidar,ticks=1000"],
        &["latency@1..9:sensor=odometry,ticks=1"],
        &[
            "stuck@3..4:sensor=lidar",
            "latency@2..6:sensor=lidar,ticks=4",
            "stuck@3..4:sensor=odometry",
            "latency@2..6:sensor=odometry,ticks=4",
        ],
        &[
            "latency@2..6:sensor=lidar,ticks=4",
            "stuck@3..4:sensor=lidar",
            "latency@1..3:sensor=lidar,ticks=2",
            "stuck@5..7:sensor=odometry",
            "stuck@4..6:sensor=odometry",
        ],
        &[
            "ghost@0..10:probability=0.7",
            "outliers@0..10:probability=0.2",
            "noise-scale@0..10:sensor=lidar,factor=2",
            "range-bias@1..9:bias_m=-0.3",
            "bearing-bias@1..9:bias_deg=-20",
            "landmark-missing@0..10:id=4",
            "stuck@4..5:sensor=lidar",
            "latency@5..7:sensor=lidar,ticks=6",
            "lidar-dropout@8..9",
            "odometry-scale@0..10:scale=0.9",
            "odometry-bias@1..9:v_bias_mps=0.3",
            "gyro-bias@1..9:bias_radps=-0.05",
            "noise-scale@0..10:sensor=odometry,factor=4",
            "stuck@4..5:sensor=odometry",
            "latency@5..7:sensor=odometry,ticks=6",
            "ice@0..10",
            "drop@0..10:topic=lidar",
            "kill@5:node=sim",
        ],
    ];
    for (n, specs) in schedules.iter().enumerate() {
        let schedule =
            FaultSchedule::new(specs.iter().map(|s| parse_spec(s).expect("spec")).collect());
        for seed in [0u64, 7, 123_456_789] {
            let mut faults = SensorFaults::new(&schedule, seed, seed_nominal(), &IDS)
                .with_landmark_noise(5, 0.0, 0.5);
            let mut print = Fingerprint::new();
            for tick in 0..600u64 {
                let odo = faults.apply_odometry(tick, time(tick), odometry_at(tick));
                print.f64(odo.v_mps);
                print.f64(odo.omega_radps);
                match faults.apply_scan(tick, time(tick), scan_at(tick)) {
                    None => print.word(u64::MAX),
                    Some(scan) => {
                        print.word(scan.len() as u64);
                        for obs in scan {
                            print.word(obs.landmark_id as u64);
                            print.f64(obs.range_m);
                            print.f64(obs.bearing_rad);
                        }
                    }
                }
            }
            let _ = writeln!(
                out,
                "schedule {n} seed {seed}: {:016x} {}",
                print.0,
                effects_text(&faults.effects())
            );
        }
    }
}

/// `index: counter=n ...` with the counters that are not 0.
fn effects_text(effects: &[(usize, FaultEffects)]) -> String {
    effects
        .iter()
        .map(|(index, effects)| {
            let debug = format!("{effects:?}");
            let inner = debug
                .trim_start_matches("FaultEffects { ")
                .trim_end_matches(" }");
            let counters: Vec<&str> = inner.split(", ").filter(|c| !c.ends_with(": 0")).collect();
            format!("{index}: {}", counters.join(" "))
        })
        .collect::<Vec<_>>()
        .join("; ")
}

fn bus_section(out: &mut String) {
    let _ = writeln!(out, "# bus stages");
    let specs = [
        "drop@0..10:topic=odometry,probability=0.2",
        "drop@2..8:topic=odometry,probability=0.5",
        "drop@0..10:topic=command,probability=1",
        "delay@1..5:topic=estimate,ticks=3",
        "delay@3..9:topic=estimate,ticks=2",
        "drop@0..10:topic=estimate,probability=0.3",
        "delay@0..10:topic=lidar,ticks=1000",
        "stuck@0..10:sensor=lidar",
    ];
    let schedule = FaultSchedule::new(specs.iter().map(|s| parse_spec(s).expect("spec")).collect());
    for seed in [0u64, 9] {
        let mut bus = BusFaults::new(&schedule, seed);
        let mut print = Fingerprint::new();
        for tick in 0..600u64 {
            for topic in BusTopic::ALL {
                print.word(u64::from(bus.drops(topic, tick, time(tick))));
                print.word(bus.delay_ticks(topic, time(tick)));
                match bus.apply(topic, tick, time(tick)) {
                    Delivery::Dropped => print.word(u64::MAX),
                    Delivery::Deliver { delay_ticks } => print.word(delay_ticks),
                }
            }
        }
        let _ = writeln!(
            out,
            "seed {seed}: {:016x} {}",
            print.0,
            effects_text(&bus.effects())
        );
    }
}
