//! Every listener guarded, with raw requests against a real `scentswarm up`:
//! the view refuses a foreign Host, a request without its token, a form's
//! text/plain body, another origin, a look-only token's fault request, a
//! body too large and one event stream too many; the world refuses a fault
//! list over its limits (named in `world/state`, the run unchanged); `up`
//! refuses a swarm the machine cannot hold before it starts anything, and a
//! view off loopback without a token. Beside each refusal, the same request
//! done right goes through, so the refusal is the guard's.

use crate::support::*;
use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant};

/// One HTTP/1.1 request on loopback `port`: the status and the body.
fn http(
    port: u16,
    method: &str,
    path: &str,
    headers: &[(&str, &str)],
    body: &[u8],
) -> (u16, String) {
    let mut s = TcpStream::connect(("127.0.0.1", port)).expect("connect to the view");
    s.set_read_timeout(Some(Duration::from_secs(10)))
        .expect("timeout");
    let mut req = format!(
        "{method} {path} HTTP/1.1\r\nConnection: close\r\nContent-Length: {}\r\n",
        body.len()
    );
    if !headers.iter().any(|(k, _)| k.eq_ignore_ascii_case("host")) {
        req.push_str(&format!("Host: 127.0.0.1:{port}\r\n"));
    }
    for (k, v) in headers {
        req.push_str(&format!("{k}: {v}\r\n"));
    }
    req.push_str("\r\n");
    s.write_all(req.as_bytes()).expect("request");
    s.write_all(body).expect("body");
    let mut out = Vec::new();
    let _ = s.read_to_end(&mut out);
    let text = String::from_utf8_lossy(&out).into_owned();
    let status = text
        .split_whitespace()
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0);
    let body = text
        .split_once("\r\n\r\n")
        .map(|(_, b)| b.to_string())
        .unwrap_or_default();
    (status, body)
}

/// A running `up` with its view, REST and router ports, and the view's two
/// tokens; dropped, it is stopped as Ctrl-C does ([`Proc`]'s drop), so that
/// it stops its agents.
struct Up {
    /// Held for its drop.
    _proc: Proc,
    view: u16,
    rest: u16,
    router: u16,
    run: String,
    operator: String,
    look: String,
    _dir: tempfile::TempDir,
}

/// `up` with a view (and its tokens) or without one.
fn up(with_view: bool) -> Up {
    let dir = tempfile::tempdir().expect("tmp");
    let (view, rest, router) = (free_port(), free_port(), free_port());
    let run = run_name("guard");
    let (view_s, rest_s, router_s) = (
        format!("127.0.0.1:{view}"),
        format!("127.0.0.1:{rest}"),
        router.to_string(),
    );
    let out = dir.path().join("run");
    let args = vec![
        "up",
        "--scenario",
        "ring",
        "--agents",
        "3",
        "--clock",
        "realtime",
        "--speed",
        "2",
        "--duration",
        "600",
        "--run",
        &run,
        "--port",
        &router_s,
        "--rest",
        &rest_s,
        "--view",
        if with_view { &view_s } else { "none" },
        "--out",
        out.to_str().expect("utf-8"),
    ];
    let log = dir.path().join("up.log");
    let proc = Proc::start(&bin("scentswarm"), &args, Some(&log));
    let tokens: Vec<String> = if with_view {
        let line = wait_for(
            "up to print its view's address",
            Duration::from_secs(30),
            || {
                let text = std::fs::read_to_string(&log).ok()?;
                text.lines()
                    .find(|l| l.starts_with("view: "))
                    .map(str::to_string)
            },
        );
        let tokens: Vec<String> = line
            .split("?token=")
            .skip(1)
            .map(|t| t.chars().take_while(char::is_ascii_alphanumeric).collect())
            .collect();
        assert_eq!(
            tokens.len(),
            2,
            "an operator's and a look-only address: {line}"
        );
        tokens
    } else {
        vec![String::new(), String::new()]
    };
    let up = Up {
        _proc: proc,
        view,
        rest,
        router,
        run,
        operator: tokens[0].clone(),
        look: tokens[1].clone(),
        _dir: dir,
    };
    let client = Client::connect(up.router);
    wait_for("the run to get going", Duration::from_secs(30), || {
        client.world_state(&up.run).filter(|s| s.tick > 1)
    });
    up
}

/// The faults the world holds now.
fn faults(c: &Client, run: &str) -> Vec<serde_json::Value> {
    let (_, v, _) = c
        .get(&format!("swarm/{run}/ctl/faults"))
        .into_iter()
        .next()
        .expect("the world answers ctl/faults");
    v["faults"].as_array().cloned().unwrap_or_default()
}

const ADD: &[u8] = br#"{"action":"add","kind":"partition","ids":[1]}"#;

#[test]
fn the_view_refuses_what_it_should_and_serves_its_token() {
    let u = up(true);
    let c = Client::connect(u.router);
    let with = |t: &str| format!("/api/info?token={t}");
    // Host: a name the view was not told to answer to (DNS rebinding) is refused first.
    let (code, body) = http(
        u.view,
        "GET",
        &with(&u.operator),
        &[("Host", &format!("evil.example:{}", u.view))],
        b"",
    );
    assert_eq!(code, 421, "{body}");
    assert!(body.contains("evil.example"), "{body}");
    let (code, _) = http(
        u.view,
        "GET",
        &with(&u.operator),
        &[("Host", &format!("localhost:{}", u.view))],
        b"",
    );
    assert_eq!(code, 200);
    // No token, a wrong one: refused; the operator's and the look-only one: served.
    assert_eq!(http(u.view, "GET", "/api/info", &[], b"").0, 401);
    assert_eq!(
        http(u.view, "GET", &with("0123456789abcdef0123"), &[], b"").0,
        401
    );
    let (code, body) = http(u.view, "GET", &with(&u.operator), &[], b"");
    assert!(
        code == 200 && body.contains("\"operator\":true"),
        "{code} {body}"
    );
    let (code, body) = http(u.view, "GET", &with(&u.look), &[], b"");
    assert!(
        code == 200 && body.contains("\"operator\":false"),
        "{code} {body}"
    );
    // The page opened with its token leaves an HttpOnly, SameSite=Strict cookie that serves the API.
    let mut s = TcpStream::connect(("127.0.0.1", u.view)).expect("connect");
    s.write_all(
        format!(
            "GET /?token={} HTTP/1.1\r\nHost: 127.0.0.1:{}\r\nConnection: close\r\n\r\n",
            u.operator, u.view
        )
        .as_bytes(),
    )
    .expect("request");
    let mut page = String::new();
    let _ = s.read_to_string(&mut page);
    let cookie = page
        .lines()
        .find_map(|l| l.strip_prefix("set-cookie: "))
        .unwrap_or_else(|| panic!("no cookie in\n{page}"));
    assert!(
        cookie.contains("HttpOnly") && cookie.contains("SameSite=Strict"),
        "{cookie}"
    );
    let pair = cookie.split(';').next().expect("name=value");
    assert_eq!(
        http(u.view, "GET", "/api/info", &[("Cookie", pair)], b"").0,
        200
    );
    assert!(
        !page.to_ascii_lowercase().contains("access-control-allow"),
        "no CORS headers"
    );

    // Changing the run: a form's text/plain body, another origin, a look-only
    // token: each refused, and the fault list stays empty.
    let post = |token: &str, headers: &[(&str, &str)], body: &[u8]| {
        http(
            u.view,
            "POST",
            &format!("/api/faults?token={token}"),
            headers,
            body,
        )
    };
    let plain = post(&u.operator, &[("Content-Type", "text/plain")], ADD);
    assert_eq!(plain.0, 415, "{plain:?}");
    let foreign = post(
        &u.operator,
        &[
            ("Content-Type", "application/json"),
            ("Origin", "http://evil.example:8080"),
        ],
        ADD,
    );
    assert_eq!(foreign.0, 403, "{foreign:?}");
    let look = post(&u.look, &[("Content-Type", "application/json")], ADD);
    assert!(
        look.0 == 403 && look.1.contains("may look but not change faults"),
        "{look:?}"
    );
    let big = vec![b' '; 64 * 1024];
    assert_eq!(
        post(&u.operator, &[("Content-Type", "application/json")], &big).0,
        413
    );
    assert!(
        faults(&c, &u.run).is_empty(),
        "a refused request changed the faults"
    );
    // Done right, from the view's own origin: the fault is added.
    let own = format!("http://127.0.0.1:{}", u.view);
    let ok = post(
        &u.operator,
        &[("Content-Type", "application/json"), ("Origin", &own)],
        ADD,
    );
    assert_eq!(ok.0, 200, "{ok:?}");
    wait_for("the fault to be in force", Duration::from_secs(30), || {
        (faults(&c, &u.run).len() == 1).then_some(())
    });

    // Event streams: 32 open at once, the 33rd refused.
    let streams: Vec<TcpStream> = (0..32)
        .map(|_| {
            let mut s = TcpStream::connect(("127.0.0.1", u.view)).expect("connect");
            s.write_all(
                format!(
                    "GET /api/stream?token={} HTTP/1.1\r\nHost: 127.0.0.1:{}\r\n\r\n",
                    u.look, u.view
                )
                .as_bytes(),
            )
            .expect("request");
            let mut head = [0u8; 12];
            s.read_exact(&mut head).expect("a status line");
            assert_eq!(&head, b"HTTP/1.1 200", "stream opens");
            s
        })
        .collect();
    let (code, body) = http(
        u.view,
        "GET",
        &format!("/api/stream?token={}", u.look),
        &[],
        b"",
    );
    assert!(
        code == 503 && body.contains("32 event streams"),
        "{code} {body}"
    );
    drop(streams);
    let _ = u.rest;
}

#[test]
fn a_fault_list_over_its_limits_is_refused_and_named() {
    let u = up(false);
    let c = Client::connect(u.router);
    let key = format!("swarm/{}/ctl/faults", u.run);
    // 100 000 loss entries, over REST as a user's curl would put them.
    let entry = r#"{"kind":"loss","probability":0.1}"#;
    let many = format!("{{\"faults\":[{}]}}", vec![entry; 100_000].join(","));
    let rest_put = || {
        let mut s = TcpStream::connect(("127.0.0.1", u.rest)).expect("REST");
        s.write_all(
            format!("PUT /{key} HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n", many.len())
                .as_bytes(),
        )
        .expect("put");
        s.write_all(many.as_bytes()).expect("body");
        let mut reply = String::new();
        let _ = s.read_to_string(&mut reply);
        reply.lines().next().unwrap_or_default().to_string()
    };
    // The REST plugin puts with Zenoh's default congestion control (drop):
    // on a loaded machine a 3.5 MB put can be dropped on its way, and is
    // then put again, as its user would. Each that arrives must be refused.
    let refused = || {
        c.world_state(&u.run)
            .filter(|st| st.fault_requests_rejected > 0)
    };
    let mut replies = Vec::new();
    for _ in 0..5 {
        replies.push(rest_put());
        let until = std::time::Instant::now() + Duration::from_secs(10);
        while refused().is_none() && std::time::Instant::now() < until {
            std::thread::sleep(Duration::from_millis(100));
        }
        if refused().is_some() {
            break;
        }
    }
    let state = wait_for(
        &format!("the refusal in world/state (REST replied {replies:?})"),
        Duration::from_secs(5),
        refused,
    );
    let why = state.fault_request_refused.expect("a reason");
    assert!(why.contains("is more than the limit of"), "{why}");
    assert!(faults(&c, &u.run).is_empty(), "the run's faults changed");
    // 257 entries, small enough to read: the entries' limit is named.
    let over = format!("{{\"faults\":[{}]}}", vec![entry; 257].join(","));
    c.put(&key, over.into_bytes());
    let state = wait_for("the second refusal", Duration::from_secs(30), || {
        c.world_state(&u.run)
            .filter(|st| st.fault_requests_rejected > 1)
    });
    assert_eq!(
        state.fault_request_refused.as_deref(),
        Some("refused: faults (entries): 257 is more than the limit of 256")
    );
    // 256 is within it.
    c.put(
        &key,
        format!("{{\"faults\":[{}]}}", vec![entry; 256].join(",")).into_bytes(),
    );
    wait_for("256 faults installed", Duration::from_secs(30), || {
        (faults(&c, &u.run).len() == 256).then_some(())
    });
}

#[test]
fn up_refuses_a_swarm_too_big_or_an_open_view_without_a_token_before_starting_anything() {
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("run");
    // `up` with `args`, which must refuse them: what it said.
    let refused = |args: &[&str]| -> String {
        let o = std::process::Command::new(bin("scentswarm"))
            .arg("up")
            .args(args)
            .args(["--port", &free_port().to_string()])
            .args(["--out", out.to_str().expect("utf-8")])
            .output()
            .expect("scentswarm up");
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        assert!(!o.status.success(), "{err}");
        err
    };
    let started = Instant::now();
    let err = refused(&["--scenario", "random", "--agents", "100000"]);
    let took = started.elapsed();
    // How long the refusal took is a figure for the notes, not a bound here.
    println!("`up --agents 100000` refused in {took:?}");
    assert!(
        err.contains(
            "--agents: 100000 agent processes do not fit on this machine, which holds about"
        ) && err.contains("scentswarm sim"),
        "{err}"
    );
    // The limit that binds is named, whichever it is on this machine.
    assert!(
        [
            "of available memory",
            "kernel.pid_max",
            "kernel.threads-max",
            "open-file limit"
        ]
        .iter()
        .any(|l| err.contains(l)),
        "{err}"
    );
    assert!(!out.exists(), "a refused run wrote its directory");
    // A view on every interface asks for a token.
    let err = refused(&["--view", "0.0.0.0:0", "--view-token", "none"]);
    assert!(err.contains("off loopback, must have a token"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
}
