//! `resetshape serve` (issue 31) over a real socket: the URL line, the token and Host
//! rules, the size limits, malformed requests, the bound on connections and jobs, a stale
//! update abandoned, the file rule, 10⁴ random requests; and the page in headless
//! Chromium driven over the DevTools protocol (a WebSocket client of a few lines below).
//!
//! References: the numbers the page shows against what `resetshape design` prints for the
//! same configuration (the command line's text, a separate client of the design job), the
//! HTTP rules against the statuses the issue names.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// A `resetshape serve` child process, killed when dropped.
struct Served {
    child: Child,
    port: u16,
    token: String,
}

impl Served {
    fn start(config: Option<&Path>) -> Self {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_resetshape"));
        cmd.args(["serve", "--port", "0"]);
        if let Some(c) = config {
            cmd.arg(c);
        }
        let mut child = cmd
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("resetshape serve starts");
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut line)
            .unwrap();
        // The one line the issue names: http://127.0.0.1:PORT/?token=TOKEN
        let rest = line
            .trim_end()
            .strip_prefix("http://127.0.0.1:")
            .unwrap_or_else(|| panic!("unexpected first line {line:?}"));
        let (port, token) = rest.split_once("/?token=").unwrap();
        assert_eq!(token.len(), 32, "128-bit token in hex: {token}");
        assert!(token.bytes().all(|c| c.is_ascii_hexdigit()));
        Self {
            child,
            port: port.parse().unwrap(),
            token: token.to_string(),
        }
    }

    fn host(&self) -> String {
        format!("127.0.0.1:{}", self.port)
    }

    /// Sends `bytes` as they are and returns the status and body of the reply.
    fn raw(&self, bytes: &[u8]) -> (u16, String) {
        let mut s = TcpStream::connect(("127.0.0.1", self.port)).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(120))).unwrap();
        // The server may answer and close before the whole request is written.
        let _ = s.write_all(bytes);
        let mut out = Vec::new();
        let _ = s.read_to_end(&mut out);
        let text = String::from_utf8_lossy(&out).into_owned();
        let status = text
            .split(' ')
            .nth(1)
            .and_then(|c| c.parse().ok())
            .unwrap_or_else(|| panic!("no status line in {text:?}"));
        let body = text
            .split_once("\r\n\r\n")
            .map(|(_, b)| b.to_string())
            .unwrap_or_default();
        (status, body)
    }

    fn get(&self, path: &str, host: &str) -> u16 {
        self.raw(format!("GET {path} HTTP/1.1\r\nHost: {host}\r\n\r\n").as_bytes())
            .0
    }

    fn post(&self, path: &str, body: &serde_json::Value) -> (u16, serde_json::Value) {
        let body = body.to_string();
        let (status, reply) = self.raw(
            format!(
                "POST {path} HTTP/1.1\r\nHost: {}\r\nX-Resetshape-Token: {}\r\n\
                 Content-Type: application/json\r\nContent-Length: {}\r\n\r\n{body}",
                self.host(),
                self.token,
                body.len()
            )
            .as_bytes(),
        );
        (
            status,
            serde_json::from_str(&reply).unwrap_or(serde_json::Value::String(reply)),
        )
    }

    fn start_toml(&self) -> String {
        let (status, body) = self.raw(
            format!(
                "GET /api/start HTTP/1.1\r\nHost: {}\r\nX-Resetshape-Token: {}\r\n\r\n",
                self.host(),
                self.token
            )
            .as_bytes(),
        );
        assert_eq!(status, 200, "{body}");
        let v: serde_json::Value = serde_json::from_str(&body).unwrap();
        v["toml"].as_str().unwrap().to_string()
    }

    fn rss_kib(&self) -> u64 {
        let status = std::fs::read_to_string(format!("/proc/{}/status", self.child.id())).unwrap();
        status
            .lines()
            .find_map(|l| l.strip_prefix("VmRSS:"))
            .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
            .unwrap()
    }

    fn alive(&mut self) -> bool {
        self.child.try_wait().unwrap().is_none()
    }
}

impl Drop for Served {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

#[test]
fn serve_answers_only_its_token_and_the_loopback_host() {
    let s = Served::start(None);
    let host = s.host();
    let tok = &s.token;
    assert_eq!(s.get("/", &host), 401, "no token");
    assert_eq!(s.get("/?token=0123", &host), 403, "wrong token");
    // The last digit changed (to 1 when it is 0: a fixed "0" equals the token 1 time in 16).
    let last = if tok.ends_with('0') { '1' } else { '0' };
    let wrong = format!("{}{last}", &tok[..31]);
    assert_eq!(
        s.get(&format!("/?token={wrong}"), &host),
        403,
        "one digit off"
    );
    assert_eq!(s.get(&format!("/?token={tok}"), &host), 200);
    assert_eq!(s.get(&format!("/page.js?token={tok}"), &host), 200);
    assert_eq!(s.get("/page.js", &host), 401, "assets need the token too");
    let local = format!("localhost:{}", s.port);
    assert_eq!(s.get(&format!("/?token={tok}"), &local), 200);
    // DNS rebinding: the browser sends the attacker's name as Host.
    for bad in [
        format!("evil.example:{}", s.port),
        "127.0.0.1".to_string(),
        format!("127.0.0.1:{}", s.port.wrapping_add(1)),
        format!("0.0.0.0:{}", s.port),
    ] {
        assert_eq!(s.get(&format!("/?token={tok}"), &bad), 421, "Host {bad}");
    }
    let (status, _) = s.raw(format!("GET /?token={tok} HTTP/1.1\r\n\r\n").as_bytes());
    assert_eq!(status, 400, "no Host header");
    // The header carries the token as well as the query.
    let (status, _) = s.raw(
        format!("GET /api/progress HTTP/1.1\r\nHost: {host}\r\nX-Resetshape-Token: {tok}\r\n\r\n")
            .as_bytes(),
    );
    assert_eq!(status, 200);
    assert_eq!(s.get(&format!("/nothing?token={tok}"), &host), 404);
    assert_eq!(s.get(&format!("/api/update?token={tok}"), &host), 405);
    // Bound to the loopback interface only.
    let out = Command::new("ss").args(["-ltn"]).output();
    if let Ok(out) = out {
        let listing = String::from_utf8_lossy(&out.stdout);
        let ours: Vec<&str> = listing
            .lines()
            .filter(|l| l.contains(&format!(":{} ", s.port)))
            .collect();
        assert!(
            ours.iter()
                .all(|l| l.contains(&format!("127.0.0.1:{}", s.port))),
            "{ours:?}"
        );
    }
}

#[test]
fn serve_refuses_oversized_and_malformed_requests() {
    let s = Served::start(None);
    let (host, tok) = (s.host(), s.token.clone());
    // A body over 1 MiB is refused from its Content-Length, before it is read.
    let (status, _) = s.raw(
        format!(
            "POST /api/update HTTP/1.1\r\nHost: {host}\r\nX-Resetshape-Token: {tok}\r\n\
             Content-Length: {}\r\n\r\n",
            2 * 1024 * 1024
        )
        .as_bytes(),
    );
    assert_eq!(status, 413);
    let long = "a".repeat(20_000);
    let (status, _) = s.raw(
        format!("GET /?token={tok} HTTP/1.1\r\nHost: {host}\r\nX-Long: {long}\r\n\r\n").as_bytes(),
    );
    assert_eq!(status, 431);
    for (bytes, want) in [
        (b"\r\n\r\n".to_vec(), 400),
        (b"GARBAGE\r\n\r\n".to_vec(), 400),
        (b"GET / HTTP/2.0\r\n\r\n".to_vec(), 505),
        (b"get / HTTP/1.1\r\n\r\n".to_vec(), 400),
        (b"GET nopath HTTP/1.1\r\n\r\n".to_vec(), 400),
        (b"GET /%zz HTTP/1.1\r\n\r\n".to_vec(), 400),
        (b"GET / HTTP/1.1\r\nno colon\r\n\r\n".to_vec(), 400),
        (vec![0xff, 0xfe, b'\r', b'\n', b'\r', b'\n'], 400),
    ] {
        assert_eq!(
            s.raw(&bytes).0,
            want,
            "{:?}",
            String::from_utf8_lossy(&bytes)
        );
    }
    let (status, _) = s.raw(
        format!(
            "POST /api/update HTTP/1.1\r\nHost: {host}\r\nX-Resetshape-Token: {tok}\r\n\
             Transfer-Encoding: chunked\r\n\r\n0\r\n\r\n"
        )
        .as_bytes(),
    );
    assert_eq!(status, 411);
    // JSON the page would never send: 400 with the reason, the server stays up.
    for body in [
        serde_json::json!(null),
        serde_json::json!({"toml": 3}),
        serde_json::json!({"toml": "", "generation": 1, "stage": "slow"}),
        serde_json::json!({"toml": "", "generation": 1, "stage": "fast", "edits": [[1, 2]]}),
    ] {
        assert_eq!(s.post("/api/update", &body).0, 400, "{body}");
    }
    let (status, _) = s.raw(
        format!(
            "POST /api/update HTTP/1.1\r\nHost: {host}\r\nX-Resetshape-Token: {tok}\r\n\
             Content-Length: 3\r\n\r\n{{{{{{"
        )
        .as_bytes(),
    );
    assert_eq!(status, 400, "not JSON");
    assert_eq!(
        s.get(&format!("/?token={tok}"), &host),
        200,
        "still serving"
    );
}

#[test]
fn serve_bounds_connections_and_abandons_a_stale_update() {
    let mut s = Served::start(None);
    let toml = s.start_toml();
    // Connections that send nothing hold their slot until the read timeout; beyond the
    // bound the server answers 503 at once. The previous request's thread frees its slot
    // just after its reply ends (it shuts the socket down first), so an idle connection
    // made in between can itself be refused and hold nothing: when a request is still
    // admitted (401) with MAX_CONNECTIONS idle ones open, one more is opened, at most 8
    // more in all — a server without the bound never answers 503 and fails.
    let bound = resetshape_app::serve::MAX_CONNECTIONS;
    let connect = || TcpStream::connect(("127.0.0.1", s.port)).unwrap();
    let mut idle: Vec<TcpStream> = (0..bound).map(|_| connect()).collect();
    let status = loop {
        std::thread::sleep(Duration::from_millis(300));
        let t = Instant::now();
        let status = s.get("/", &s.host());
        eprintln!("status {status} with {} idle connections", idle.len());
        if status == 503 {
            assert!(t.elapsed() < Duration::from_secs(2), "503 at once");
            break status;
        }
        if idle.len() == bound + 8 {
            break status;
        }
        idle.push(connect());
    };
    assert_eq!(status, 503);
    drop(idle);
    std::thread::sleep(Duration::from_millis(300));
    assert_eq!(s.get(&format!("/?token={}", s.token), &s.host()), 200);

    // A full-stage job of generation 1, then a change (generation 2): the old job stops
    // between its stages and says so, the new one is answered.
    let port = s.port;
    let (host, tok, text) = (s.host(), s.token.clone(), toml.clone());
    let old = std::thread::spawn(move || {
        Served::raw_to(
            port,
            &host,
            &tok,
            &serde_json::json!({
            "toml": text, "edits": [["cglp.gamma", "0.35"]], "generation": 1, "stage": "full"}),
        )
    });
    std::thread::sleep(Duration::from_millis(150));
    let (status, new) = s.post(
        "/api/update",
        &serde_json::json!({"toml": toml, "edits": [["cglp.gamma", "0.4"]], "generation": 2, "stage": "fast"}),
    );
    assert_eq!(status, 200, "{new}");
    assert_eq!(new["generation"], 2);
    let (status, old) = old.join().unwrap();
    assert_eq!(status, 200, "{old}");
    assert_eq!(
        old["stale"], true,
        "the generation-1 job was not abandoned: {old}"
    );
    assert!(s.alive());
}

impl Served {
    fn raw_to(
        port: u16,
        host: &str,
        tok: &str,
        body: &serde_json::Value,
    ) -> (u16, serde_json::Value) {
        let body = body.to_string();
        let mut st = TcpStream::connect(("127.0.0.1", port)).unwrap();
        st.write_all(
            format!(
                "POST /api/update HTTP/1.1\r\nHost: {host}\r\nX-Resetshape-Token: {tok}\r\n\
                 Content-Length: {}\r\n\r\n{body}",
                body.len()
            )
            .as_bytes(),
        )
        .unwrap();
        let mut out = String::new();
        st.read_to_string(&mut out).unwrap();
        let status = out.split(' ').nth(1).unwrap().parse().unwrap();
        let body = out.split_once("\r\n\r\n").unwrap().1;
        (status, serde_json::from_str(body).unwrap())
    }
}

#[test]
fn serve_reads_no_file_the_user_did_not_name_or_upload() {
    let s = Served::start(None);
    let toml = s.start_toml();
    let edited = toml.replacen(
        "kind = \"piezo\"          # or \"tf\" (num, den) or \"frf\" (path = \"file\", docs/guide.md \"Measured FRFs\")\nke = 10.0               # amplifier gain\nfe_hz = 935.0           # electrical corner frequency\nkm = 0.4986             # mechanical DC gain, µm/V\nfm_hz = 747.0           # resonance\nzeta_m = 0.0089         # resonance damping",
        "kind = \"frf\"\ncsv = \"/etc/hostname\"",
        1,
    );
    assert_ne!(edited, toml);
    let (status, reply) = s.post(
        "/api/update",
        &serde_json::json!({"toml": edited, "generation": 1, "stage": "fast"}),
    );
    assert_eq!(status, 422, "{reply}");
    let message = reply["error"]["message"].as_str().unwrap();
    assert!(
        message.contains("/etc/hostname") && message.contains("uploaded"),
        "{message}"
    );
    // An uploaded FRF table is read: the repository's noisy P-621 data.
    let frf = std::fs::read_to_string(crate::common::data("p621_frf_noisy.csv")).unwrap();
    let (status, reply) = s.post(
        "/api/upload",
        &serde_json::json!({"name": "p621_frf_noisy.csv", "content": frf, "toml": toml}),
    );
    assert_eq!(status, 200, "{reply}");
    let uploaded = reply["toml"].as_str().unwrap();
    assert!(uploaded.contains("kind = \"frf\""), "{uploaded}");
}

#[test]
fn serve_load_reads_every_format_of_the_importer() {
    let s = Served::start(None);
    let toml = s.start_toml();
    // Reference: the data rows of each file counted here, independently of the importer
    // (lines that are neither blank, a comment, nor the header naming the columns).
    let rows = |text: &str| {
        text.lines()
            .map(str::trim)
            .filter(|l| !l.is_empty() && !l.starts_with(['#', '!', '*', '%']))
            .filter(|l| l.starts_with(|c: char| c.is_ascii_digit()))
            .count()
    };
    // A headerless .frd (read by its convention), a MATLAB table in rad/s with tabs and a
    // coherence column, a Keysight-style CSV in dB and degrees.
    for name in [
        "p621_set_2_1.25V.frd",
        "p621_set_3_2.5V.txt",
        "p621_set_1_0.5V.csv",
    ] {
        let content = std::fs::read_to_string(crate::common::data(name)).unwrap();
        let (status, reply) = s.post(
            "/api/upload",
            &serde_json::json!({"name": name, "content": content, "toml": toml}),
        );
        assert_eq!(status, 200, "{name}: {reply}");
        let uploaded = reply["toml"].as_str().unwrap();
        assert!(uploaded.contains("kind = \"frf\""), "{uploaded}");
        let read = reply["read"][0].as_str().unwrap();
        let points = format!("read {} points", rows(&content));
        assert!(read.contains(&points), "{name}: {read} (expected {points})");
    }
    // Two members in one file (a `set` column) become a set.
    let member = |label: &str, name: &str| {
        std::fs::read_to_string(crate::common::data(name))
            .unwrap()
            .lines()
            .filter(|l| l.starts_with(|c: char| c.is_ascii_digit()))
            .map(|l| format!("{label}, {l}"))
            .collect::<Vec<_>>()
            .join("\n")
    };
    let set = format!(
        "set, f_hz, mag_db, phase_deg, coherence\n{}\n{}\n",
        member("low", "p621_set_1_0.5V.csv"),
        member("high", "p621_set_4_3.75V.csv")
    );
    let (status, reply) = s.post(
        "/api/upload",
        &serde_json::json!({"name": "two.csv", "content": set, "toml": toml}),
    );
    assert_eq!(status, 200, "{reply}");
    assert!(reply["toml"]
        .as_str()
        .unwrap()
        .contains("kind = \"frf_set\""));
    assert_eq!(reply["read"].as_array().unwrap().len(), 2, "{reply}");
    // A file the importer refuses is named with its line, and nothing changes.
    let (status, reply) = s.post(
        "/api/upload",
        &serde_json::json!({"name": "bad.csv", "content": "f_hz, re, im\n10, 1, x\n", "toml": toml}),
    );
    assert_eq!(status, 422, "{reply}");
    let message = reply["error"]["message"].as_str().unwrap();
    assert!(
        message.contains("bad.csv") && message.contains("line 2"),
        "{message}"
    );
}

/// The numbers of `resetshape design`'s text: the CgLp's `fc at κ = 1 / κ̄` line's first
/// number and its `PM over κ` range, as printed.
fn printed_cglp(text: &str) -> (String, String) {
    let cglp = &text[text.find("\nCgLp").expect("a CgLp section")..];
    let fc = cglp
        .lines()
        .find(|l| l.trim_start().starts_with("fc at κ = 1 / κ̄"))
        .unwrap();
    let fc1 = fc.split_whitespace().nth(7).unwrap().to_string();
    let pm = cglp
        .lines()
        .find(|l| l.trim_start().starts_with("PM over κ ∈ [1, κ̄]"))
        .unwrap();
    let band = pm
        .trim_start()
        .trim_start_matches("PM over κ ∈ [1, κ̄]")
        .trim()
        .trim_end_matches("deg")
        .trim()
        .to_string();
    (fc1, band)
}

fn design_printed(config: &Path) -> (String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_resetshape"))
        .args(["design", "--quiet"])
        .arg(config)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    printed_cglp(&String::from_utf8_lossy(&out.stdout))
}

/// The p621 example with γ and fr as given.
fn p621_with(gamma: &str, fr_hz: &str) -> String {
    let text = resetshape_app::commands::example_toml(resetshape_app::commands::Example::P621);
    let edited = text
        .replacen("gamma = 0.3 ", &format!("gamma = {gamma} "), 1)
        .replacen("fr_hz = 324.0 ", &format!("fr_hz = {fr_hz} "), 1);
    assert_ne!(edited, text);
    edited
}

/// A server on the built-in problem and its answer to one update of `stage` with
/// γ = 0.4 and fr = 350 Hz (the edit the tests compare with `design` of the same file).
fn edited_update(stage: &str) -> (Served, serde_json::Value) {
    let s = Served::start(None);
    let toml = s.start_toml();
    let (status, u) = s.post(
        "/api/update",
        &serde_json::json!({"toml": toml, "edits": [["cglp.gamma", "0.4"], ["cglp.fr_hz", "350"]],
                            "generation": 1, "stage": stage}),
    );
    assert_eq!(status, 200, "{u}");
    (s, u)
}

#[test]
fn serve_update_shows_the_digits_design_prints() {
    let (s, u) = edited_update("fast");
    let toml = s.start_toml();
    let number = |id: &str| {
        u["numbers"]
            .as_array()
            .unwrap()
            .iter()
            .find(|n| n["id"] == id)
            .unwrap()["value"]
            .as_str()
            .unwrap()
            .to_string()
    };
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("edited.toml");
    std::fs::write(&cfg, p621_with("0.4", "350")).unwrap();
    let (fc1, band) = design_printed(&cfg);
    assert_eq!(number("cglp.fc1_hz"), fc1);
    assert_eq!(number("cglp.pm_band_deg"), band);
    let ids = figure_ids(&u);
    assert_eq!(
        ids,
        ["bode-open-loop", "sensitivity", "s1-sinf", "robustness"]
    );
    // Bad input: the field's typed path, the message every command gives.
    let (status, e) = s.post(
        "/api/update",
        &serde_json::json!({"toml": toml, "edits": [["cglp.gamma", "7"]], "generation": 2, "stage": "fast"}),
    );
    assert_eq!(status, 422);
    assert_eq!(e["error"]["field"], "cglp.gamma");
    assert!(e["error"]["message"]
        .as_str()
        .unwrap()
        .contains("must lie in [-1, 1]"));
}

/// `resetshape design`'s stability line of the CgLp section: (base-linear stable,
/// frequency-domain H_β (θ_N), σ₂ %, H_β LMI) as printed.
fn printed_cglp_verdicts(text: &str) -> (String, String, String, String) {
    let cglp = &text[text.find("\nCgLp").expect("a CgLp section")..];
    let line = cglp
        .lines()
        .find(|l| l.trim_start().starts_with("stability over κ"))
        .unwrap();
    let after = |key: &str| {
        let at = line
            .find(key)
            .unwrap_or_else(|| panic!("no `{key}` in {line}"))
            + key.len();
        line[at..]
            .trim_start()
            .split([',', ' '])
            .next()
            .unwrap()
            .to_string()
    };
    (
        after("base-linear stable"),
        after("(θ_N)"),
        after("σ₂ ≤"),
        after("H_β LMI"),
    )
}

/// The ids of an update's figures, in order.
fn figure_ids(update: &serde_json::Value) -> Vec<&str> {
    update["figures"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["id"].as_str().unwrap())
        .collect()
}

/// What `resetshape COMMAND --quiet CONFIG` prints (it must succeed).
fn printed(command: &str, config: &Path) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_resetshape"))
        .args([command, "--quiet"])
        .arg(config)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{command}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).to_string()
}

/// What `resetshape simulate --quiet` prints for `config`.
fn simulate_text(config: &Path) -> String {
    printed("simulate", config)
}

/// What `resetshape design --quiet` prints for `config`.
fn design_text(config: &Path) -> String {
    printed("design", config)
}

/// `resetshape simulate`'s table row of `controller` at `kappa` for the reference whose
/// label starts with `reference`: (OS %, resets) as printed.
fn simulate_printed(
    text: &str,
    controller: &str,
    kappa: &str,
    reference: &str,
) -> (String, String) {
    let row = text
        .lines()
        .find(|l| {
            let w: Vec<&str> = l.split_whitespace().collect();
            w.len() > 3 && w[0] == controller && w[1] == kappa && w[2].starts_with(reference)
        })
        .unwrap_or_else(|| panic!("no row {controller} {kappa} {reference} in\n{text}"));
    let w: Vec<&str> = row.split_whitespace().collect();
    // controller, κ, reference (one or more words), OS %, rise, settle, IAE, resets
    let n = w.len();
    (w[n - 5].to_string(), w[n - 1].to_string())
}

/// The page stage (what the page runs after every change) on the edited P-621 loop.
/// References: `resetshape design`'s printed fc(1), PM band and stability line (the full
/// scope, which also solves the LMI the page leaves to the report), and `resetshape
/// simulate`'s table (the exact simulation of every controller at 1, 1.3 and κ̄)
/// for the CgLp's step overshoot and resets at κ = 1 and κ̄.
#[test]
fn serve_page_stage_shows_what_design_and_simulate_print() {
    let (_server, u) = edited_update("page");
    assert_eq!(u["stage"], "page");
    let number = |id: &str| {
        u["numbers"]
            .as_array()
            .unwrap()
            .iter()
            .find(|n| n["id"] == id)
            .unwrap_or_else(|| panic!("no number {id} in {}", u["numbers"]))["value"]
            .as_str()
            .unwrap()
            .to_string()
    };
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("edited.toml");
    std::fs::write(&cfg, p621_with("0.4", "350")).unwrap();
    let design = design_text(&cfg);
    let (fc1, band) = printed_cglp(&design);
    assert_eq!(number("cglp.fc1_hz"), fc1);
    assert_eq!(number("cglp.pm_band_deg"), band);
    let (base, theta, sigma2, _) = printed_cglp_verdicts(&design);
    assert_eq!(number("cglp.base_linear"), base);
    assert_eq!(number("cglp.theta_n"), theta);
    assert_eq!(number("cglp.sigma2_pct"), sigma2);
    assert_eq!(
        number("cglp.h_beta_lmi"),
        resetshape_app::serve::text::LMI_ON_REQUEST
    );

    let simulated = simulate_text(&cfg);
    // κ̄ = 1.6165 (`[uncertainty] kappa_max` of the P-621 configuration), as simulate prints it.
    for (kappa, at) in [("1.0000", "1"), ("1.6165", "_kmax")] {
        let (os, resets) = simulate_printed(&simulated, "cglp", kappa, "step");
        assert_eq!(
            number(&format!("cglp.step_overshoot{at}_pct")),
            os,
            "κ = {kappa}"
        );
        assert_eq!(
            number(&format!("cglp.step_resets{at}")),
            resets,
            "κ = {kappa}"
        );
        let (_, resets) = simulate_printed(&simulated, "cglp", kappa, "sine");
        assert_eq!(
            number(&format!("cglp.sine_resets{at}")),
            resets,
            "κ = {kappa}"
        );
    }
    // The two-resets verdict is the sign of the smallest margin shown beside it.
    let margin: f64 = number("cglp.two_resets_margin").parse().unwrap();
    assert_eq!(
        number("cglp.two_resets"),
        if margin > 0.0 { "yes" } else { "NO" }
    );
    let ids = figure_ids(&u);
    assert_eq!(
        ids,
        [
            "bode-open-loop",
            "sensitivity",
            "s1-sinf",
            "robustness",
            "resets-per-period",
            "step-response",
            "sine-error"
        ]
    );
}

/// SplitMix64 (Steele, Lea & Flood, OOPSLA 2014): the fuzz test's seeded draws.
struct Rng(u64);

impl Rng {
    fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[test]
fn serve_survives_ten_thousand_random_requests() {
    let mut s = Served::start(None);
    let toml = s.start_toml();
    let (host, tok) = (s.host(), s.token.clone());
    let mut rng = Rng(31);
    let pick = |n: usize, rng: &mut Rng| (rng.next_f64() * n as f64) as usize;
    let paths = [
        "/",
        "/page.js",
        "/page.css",
        "/api/start",
        "/api/progress",
        "/api/update",
        "/api/tune",
        "/api/save",
        "/api/export",
        "/api/upload",
        "/x",
        "/%",
        "//",
        "/api/",
    ];
    let methods = ["GET", "POST", "PUT", "get", "", "DELETE", "G ET"];
    let keys = [
        "cglp.gamma",
        "cglp.fr_hz",
        "plant.ke",
        "linear[0].fi_hz",
        "linear[9].x",
        "uncertainty.kappa_max",
        "requirements.pm_min_deg",
        "",
        "a..b",
        "[0]",
        "cglp",
    ];
    let literals = [
        "-1e400", "nan", "\"x\"", "[1,", "0", "1e308", "{a=1}", "", "0.3", "\u{0}",
    ];
    let mut rss_after_warmup = 0;
    let t0 = Instant::now();
    for i in 0..10_000 {
        let kind = pick(10, &mut rng);
        let bytes: Vec<u8> = match kind {
            // Random bytes.
            0 => (0..pick(300, &mut rng))
                .map(|_| pick(256, &mut rng) as u8)
                .collect(),
            // A random request line and headers, with or without the token and Host.
            1..=4 => {
                let m = methods[pick(methods.len(), &mut rng)];
                let p = paths[pick(paths.len(), &mut rng)];
                let q = match pick(3, &mut rng) {
                    0 => format!("?token={tok}"),
                    1 => "?token=".into(),
                    _ => String::new(),
                };
                let h = match pick(3, &mut rng) {
                    0 => host.clone(),
                    1 => "evil:1".into(),
                    _ => String::new(),
                };
                let len = pick(50, &mut rng);
                let cl = match pick(4, &mut rng) {
                    0 => format!("Content-Length: {}\r\n", len + pick(20, &mut rng)),
                    1 => "Content-Length: x\r\n".into(),
                    _ => format!("Content-Length: {len}\r\n"),
                };
                let body: String = (0..len)
                    .map(|_| char::from(32 + pick(95, &mut rng) as u8))
                    .collect();
                format!("{m} {p}{q} HTTP/1.1\r\nHost: {h}\r\n{cl}\r\n{body}").into_bytes()
            }
            // JSON to the jobs with random edits: mostly invalid values; a few valid ones
            // run the design job (fast stage).
            _ => {
                let p = if i % 50 == 0 && i % 200 != 0 {
                    [
                        "/api/update",
                        "/api/save",
                        "/api/tune",
                        "/api/export",
                        "/api/upload",
                    ][pick(5, &mut rng)]
                } else {
                    "/api/update"
                };
                let lit = if i % 200 == 0 {
                    format!("{}", 0.3 + 0.2 * rng.next_f64())
                } else {
                    literals[pick(literals.len(), &mut rng)].to_string()
                };
                let key = if i % 200 == 0 {
                    "cglp.gamma"
                } else {
                    keys[pick(keys.len(), &mut rng)]
                };
                let text = if pick(5, &mut rng) == 0 {
                    "[[[".to_string()
                } else {
                    toml.clone()
                };
                let body = serde_json::json!({"toml": text, "edits": [[key, lit]], "generation": i,
                    "stage": "fast", "fs_hz": "1e12", "name": "a.toml", "content": "x"})
                .to_string();
                format!("POST {p} HTTP/1.1\r\nHost: {host}\r\nX-Resetshape-Token: {tok}\r\nContent-Length: {}\r\n\r\n{body}", body.len()).into_bytes()
            }
        };
        let mut st = TcpStream::connect(("127.0.0.1", s.port)).unwrap();
        st.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
        let _ = st.write_all(&bytes);
        let _ = st.shutdown(std::net::Shutdown::Write);
        let mut out = Vec::new();
        let _ = st.read_to_end(&mut out);
        let text = String::from_utf8_lossy(&out);
        assert!(
            text.starts_with("HTTP/1.1 "),
            "request {i} got no reply: {:?}",
            String::from_utf8_lossy(&bytes)
        );
        let status: u16 = text[9..12].parse().unwrap();
        assert!(status != 500, "request {i}: a job failed unexpectedly");
        if i == 1000 {
            rss_after_warmup = s.rss_kib();
        }
    }
    assert!(s.alive(), "the server exited");
    let rss = s.rss_kib();
    eprintln!(
        "fuzz: 10^4 requests in {:.1} s, RSS {rss_after_warmup} → {rss} KiB",
        t0.elapsed().as_secs_f64()
    );
    assert!(
        rss < rss_after_warmup + 64 * 1024,
        "RSS grew from {rss_after_warmup} to {rss} KiB"
    );
    assert_eq!(s.get(&format!("/?token={tok}"), &host), 200);
}

/// The text of the element `id` in the page.
fn dom_text(b: &mut crate::cdp::Browser, id: &str) -> String {
    b.eval(&format!("document.getElementById({id:?}).textContent"))
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_else(|| panic!("no element {id}"))
}

/// Types `text` into the input of the configuration key `path`, as a person would (focus,
/// select, insert: the page hears `input` events).
fn type_into(b: &mut crate::cdp::Browser, path: &str, text: &str) {
    let id = format!("f:{path}");
    let found = b.eval(&format!(
        "(() => {{ const i = document.getElementById({id:?}); i.focus(); i.select(); return true; }})()"
    ));
    assert_eq!(found, Some(serde_json::Value::Bool(true)), "no input {id}");
    b.call("Input.insertText", serde_json::json!({ "text": text }));
}

/// The last update (both stages) is on screen and no edit is pending.
const SETTLED: &str = "document.body.dataset.done !== '' && \
    document.body.dataset.done === String(window.resetshape.generation) && \
    window.resetshape.edits.size === 0";

/// Reference: `resetshape design`'s printed digits for the same configuration (the page's
/// edits written into the TOML by hand; the tuner's optimum from `example p621-tuned`; the
/// saved file designed again). The screenshot goes to `docs/img/serve.png` with
/// `RESETSHAPE_BLESS=1`.
#[test]
#[cfg_attr(
    not(resetshape_chromium),
    ignore = "needs headless Chromium on PATH when the tests are built (apt-get install chromium)"
)]
fn serve_page_in_headless_chromium_matches_design() {
    let s = Served::start(None);
    let mut b = crate::cdp::Browser::start(crate::common::chromium(), 1600, 1400);
    let long = Duration::from_secs(600);
    b.call("Page.enable", serde_json::json!({}));
    b.call(
        "Page.setDownloadBehavior",
        serde_json::json!({ "behavior": "deny" }),
    );
    b.call(
        "Emulation.setDeviceMetricsOverride",
        serde_json::json!({"width": 1600, "height": 1400, "deviceScaleFactor": 1, "mobile": false}),
    );
    let url = format!("http://127.0.0.1:{}/?token={}", s.port, s.token);
    b.call("Page.navigate", serde_json::json!({ "url": url }));
    b.wait_for(&format!("location.href === {url:?} && {SETTLED}"), long);
    let start_fc = dom_text(&mut b, "n:cglp.fc1_hz");
    assert_eq!(
        dom_text(&mut b, "r:cglp.fc1_hz"),
        start_fc,
        "the loaded design is pinned"
    );

    type_into(&mut b, "cglp.gamma", "0.4");
    std::thread::sleep(Duration::from_millis(30));
    type_into(&mut b, "cglp.fr_hz", "350");
    std::thread::sleep(Duration::from_millis(300));
    b.wait_for(SETTLED, long);
    let dir = tempfile::tempdir().unwrap();
    let edited = dir.path().join("edited.toml");
    std::fs::write(&edited, p621_with("0.4", "350")).unwrap();
    let design = design_text(&edited);
    let (fc1, band) = printed_cglp(&design);
    assert_eq!(dom_text(&mut b, "n:cglp.fc1_hz"), fc1);
    assert_eq!(dom_text(&mut b, "n:cglp.pm_band_deg"), band);
    assert_eq!(
        dom_text(&mut b, "r:cglp.fc1_hz"),
        start_fc,
        "the reference stays"
    );
    // A time-response number: the CgLp's exact step overshoot at κ = 1, as simulate prints it.
    let (os, _) = simulate_printed(&simulate_text(&edited), "cglp", "1.0000", "step");
    assert_eq!(dom_text(&mut b, "n:cglp.step_overshoot1_pct"), os);

    // Input event to redrawn figures (performance.now(), the 100 ms debounce included).
    let timings = b.eval("JSON.stringify(window.resetshape.timings)").unwrap();
    eprintln!(
        "serve: input-to-redraw timings (ms): {}",
        timings.as_str().unwrap()
    );

    // Every figure drawn: axis labels and at least one curve.
    let figures = b
        .eval(
            "[...document.querySelectorAll('#figures figure')].map(f => [f.id, \
             f.querySelectorAll('path.series').length, \
             (f.querySelector('text.x-label') || {}).textContent || '', \
             f.querySelectorAll('text.y-label').length])",
        )
        .unwrap();
    let figures = figures.as_array().unwrap();
    assert!(figures.len() >= 7, "{figures:?}");
    for f in figures {
        assert!(f[1].as_u64().unwrap() >= 1, "no curve in {f}");
        assert!(!f[2].as_str().unwrap().is_empty(), "no x label in {f}");
        assert!(f[3].as_u64().unwrap() >= 1, "no y label in {f}");
    }
    let shot = b.call(
        "Page.captureScreenshot",
        serde_json::json!({"format": "png", "captureBeyondViewport": false}),
    );
    let png_bytes = crate::cdp::base64_decode(shot["data"].as_str().unwrap());
    let decoder = png::Decoder::new(std::io::Cursor::new(&png_bytes));
    let info = decoder.read_info().unwrap().info().clone();
    assert_eq!((info.width, info.height), (1600, 1400));
    let dest = if std::env::var_os("RESETSHAPE_BLESS").is_some() {
        std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("docs/img/serve.png")
    } else {
        dir.path().join("serve.png")
    };
    std::fs::write(&dest, &png_bytes).unwrap();

    // On request: the report's stage (the DF prediction, the H_β LMI, every figure).
    b.eval("document.getElementById('report').click()");
    b.wait_for(
        "document.body.dataset.report === String(window.resetshape.generation)",
        long,
    );
    let (.., lmi) = printed_cglp_verdicts(&design);
    assert_eq!(dom_text(&mut b, "n:cglp.h_beta_lmi"), lmi);
    assert_eq!(
        dom_text(&mut b, "n:cglp.step_overshoot1_pct"),
        os,
        "the page's numbers stay"
    );
    let report_figures = b
        .eval("document.querySelectorAll('#figures figure').length")
        .unwrap();
    assert!(
        report_figures.as_u64().unwrap() > figures.len() as u64,
        "the report adds figures: {report_figures} after {}",
        figures.len()
    );

    // Tune: the tuner's optimum, as `design` prints it for the tuned example.
    b.eval("document.getElementById('tune').click()");
    std::thread::sleep(Duration::from_millis(300));
    b.wait_for(
        &format!("document.body.dataset.tuned !== undefined && {SETTLED}"),
        long,
    );
    let tuned = dir.path().join("tuned.toml");
    std::fs::write(
        &tuned,
        resetshape_app::commands::example_toml(resetshape_app::commands::Example::P621Tuned),
    )
    .unwrap();
    let (fc1, band) = design_printed(&tuned);
    assert_eq!(dom_text(&mut b, "n:cglp.fc1_hz"), fc1);
    assert_eq!(dom_text(&mut b, "n:cglp.pm_band_deg"), band);

    // Save: the TOML downloaded designs to the numbers on screen.
    b.eval("document.getElementById('save').click()");
    b.wait_for("typeof window.resetshape.saved === 'string'", long);
    let saved_text = b.eval("window.resetshape.saved").unwrap();
    let saved = dir.path().join("saved.toml");
    std::fs::write(&saved, saved_text.as_str().unwrap()).unwrap();
    let (fc1, band) = design_printed(&saved);
    assert_eq!(dom_text(&mut b, "n:cglp.fc1_hz"), fc1);
    assert_eq!(dom_text(&mut b, "n:cglp.pm_band_deg"), band);

    // Bad input: shown beside its field, the last valid design stays.
    type_into(&mut b, "cglp.gamma", "7");
    std::thread::sleep(Duration::from_millis(300));
    b.wait_for("document.body.dataset.error === 'cglp.gamma'", long);
    let beside = dom_text(&mut b, "e:cglp.gamma");
    assert!(beside.contains("must lie in [-1, 1]"), "{beside}");
    assert_eq!(
        dom_text(&mut b, "n:cglp.fc1_hz"),
        fc1,
        "the last valid design stays"
    );
}
