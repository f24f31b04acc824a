//! Who may use the view, checked on every request before anything else, as a
//! notebook server guards itself:
//!
//! 1. the `Host` must be one the view answers to: an IP address (a browser
//!    that reached it by address), `localhost`, or a name it was given
//!    (`--view-host`); anything else is refused with 421, so a page that
//!    rebinds its own DNS name to 127.0.0.1 gets nothing;
//! 2. every `/api/` request needs a token: `?token=` or the cookie that
//!    opening the page with its token leaves (HttpOnly, SameSite=Strict, so no
//!    other site's page sends it); a view may have two, the operator's (may
//!    change faults) and a look-only one;
//! 3. a request that changes the run must say `Content-Type: application/json`
//!    (415 otherwise: a plain HTML form cannot) and, when the browser sends an
//!    `Origin`, come from the view's own (403 otherwise);
//! 4. bodies are at most [`MAX_BODY_BYTES`] (413) and at most
//!    [`MAX_STREAMS`] event streams are open at once (503).
//!
//! No response carries a CORS header, so no other origin can read one.

use axum::extract::{Request, State};
use axum::http::{HeaderMap, Method, StatusCode, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use serde_json::json;
use std::net::IpAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

/// The largest request body the view reads, bytes.
pub const MAX_BODY_BYTES: usize = 16 * 1024;

/// The most event streams (`/api/stream`) open at once.
pub const MAX_STREAMS: usize = 32;

/// How a request may use the view.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Access {
    /// Look, and change faults (as far as the view's own credentials allow).
    Operator,
    /// Look only.
    Look,
}

/// A view's tokens: none at all (`--view-token none`, loopback only), or an
/// operator's and, for a view that may change faults, a look-only one.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Tokens {
    operator: Option<String>,
    look: Option<String>,
}

impl Tokens {
    /// No token: whoever reaches the address uses the view.
    pub fn none() -> Self {
        Self {
            operator: None,
            look: None,
        }
    }

    /// Random tokens (`given` as the operator's when there is one): an
    /// operator's and a look-only one when the view may change faults, a
    /// look-only one when it may not.
    pub fn new(given: Option<&str>, may_change: bool) -> Self {
        let main = given.map_or_else(random_token, str::to_string);
        if may_change {
            Self {
                operator: Some(main),
                look: Some(random_token()),
            }
        } else {
            Self {
                operator: None,
                look: Some(main),
            }
        }
    }

    /// The view's tokens as `--view-token` / `--token` spell them (`none`, a
    /// token of at least 16 characters, or nothing: random).
    pub fn from_flag(flag: Option<&str>, may_change: bool) -> anyhow::Result<Self> {
        match flag {
            Some(t) if t.eq_ignore_ascii_case("none") => Ok(Self::none()),
            Some(t)
                if t.len() < 16
                    || !t
                        .chars()
                        .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_') =>
            {
                anyhow::bail!(
                    "a view token is `none` or at least 16 letters, digits, '-' or '_' (got {} characters)",
                    t.len()
                )
            }
            given => Ok(Self::new(given, may_change)),
        }
    }

    /// Whether the view asks for no token.
    pub fn is_none(&self) -> bool {
        self.operator.is_none() && self.look.is_none()
    }

    /// The token a person opens the view with (the operator's, else the look-only one).
    pub fn main(&self) -> Option<&str> {
        self.operator.as_deref().or(self.look.as_deref())
    }

    /// The look-only token of a view that also has an operator's.
    pub fn look_only(&self) -> Option<&str> {
        self.operator.as_ref().and(self.look.as_deref())
    }

    /// What `token` lets a request do (none: no access).
    fn access(&self, token: Option<&str>) -> Option<Access> {
        if self.is_none() {
            return Some(Access::Operator);
        }
        let token = token?;
        if self.operator.as_deref().is_some_and(|t| same(t, token)) {
            Some(Access::Operator)
        } else if self.look.as_deref().is_some_and(|t| same(t, token)) {
            Some(Access::Look)
        } else {
            None
        }
    }
}

/// 32 random bytes as hex.
fn random_token() -> String {
    use rand::RngExt;
    let bytes: [u8; 32] = rand::rng().random();
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// Compares two tokens in time that does not depend on where they differ.
fn same(a: &str, b: &str) -> bool {
    a.len() == b.len()
        && a.bytes()
            .zip(b.bytes())
            .fold(0u8, |acc, (x, y)| acc | (x ^ y))
            == 0
}

/// The view's guard: its tokens, the names it answers to, its port, and the
/// event streams open now.
#[derive(Debug)]
pub struct Guard {
    tokens: Tokens,
    hosts: Vec<String>,
    port: u16,
    streams: AtomicUsize,
}

impl Guard {
    /// The guard of a view on `port` with `tokens`, answering to IP addresses,
    /// `localhost` and `hosts`.
    pub fn new(tokens: Tokens, port: u16, hosts: &[String]) -> Arc<Self> {
        Arc::new(Self {
            tokens,
            hosts: hosts.iter().map(|h| h.to_ascii_lowercase()).collect(),
            port,
            streams: AtomicUsize::new(0),
        })
    }

    /// Its tokens.
    pub fn tokens(&self) -> &Tokens {
        &self.tokens
    }

    /// The name of the cookie that carries the token (one per port: cookies
    /// do not tell ports apart).
    fn cookie_name(&self) -> String {
        format!("scentswarm-view-{}", self.port)
    }

    /// Whether `host` (a `Host` header's value) is one the view answers to.
    fn answers_to(&self, host: &str) -> bool {
        let name = if let Some(v6) = host.strip_prefix('[') {
            v6.split(']').next().unwrap_or_default()
        } else {
            match host.rsplit_once(':') {
                Some((n, port)) if port.chars().all(|c| c.is_ascii_digit()) => n,
                _ => host,
            }
        }
        .to_ascii_lowercase();
        name.parse::<IpAddr>().is_ok() || name == "localhost" || self.hosts.contains(&name)
    }

    /// The token a request carries: `?token=`, else the view's cookie.
    fn token_of(&self, req: &Request) -> Option<String> {
        if let Some(q) = req.uri().query() {
            for pair in q.split('&') {
                if let Some(t) = pair.strip_prefix("token=") {
                    return Some(t.to_string());
                }
            }
        }
        let name = self.cookie_name();
        req.headers()
            .get_all(header::COOKIE)
            .iter()
            .filter_map(|v| v.to_str().ok())
            .flat_map(|v| v.split(';'))
            .filter_map(|c| c.trim().split_once('='))
            .find(|(k, _)| *k == name)
            .map(|(_, v)| v.to_string())
    }

    /// A counted event stream, or none when [`MAX_STREAMS`] are open.
    pub fn open_stream(self: &Arc<Self>) -> Option<StreamSlot> {
        let now = self.streams.fetch_add(1, Ordering::AcqRel);
        if now >= MAX_STREAMS {
            self.streams.fetch_sub(1, Ordering::AcqRel);
            return None;
        }
        Some(StreamSlot(Arc::clone(self)))
    }
}

/// One open event stream, counted until dropped.
#[derive(Debug)]
pub struct StreamSlot(Arc<Guard>);

impl Drop for StreamSlot {
    fn drop(&mut self) {
        self.0.streams.fetch_sub(1, Ordering::AcqRel);
    }
}

/// A refusal: the status and one sentence.
fn refuse(code: StatusCode, message: impl std::fmt::Display) -> Response {
    (code, axum::Json(json!({ "error": message.to_string() }))).into_response()
}

/// Whether `headers` say the body is JSON.
fn is_json(headers: &HeaderMap) -> bool {
    headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.split(';').next())
        .is_some_and(|v| v.trim().eq_ignore_ascii_case("application/json"))
}

/// The checks, in order, before any handler.
pub async fn check(State(g): State<Arc<Guard>>, mut req: Request, next: Next) -> Response {
    let host = req
        .headers()
        .get(header::HOST)
        .and_then(|v| v.to_str().ok())
        .unwrap_or("")
        .to_string();
    if !g.answers_to(&host) {
        return refuse(
            StatusCode::MISDIRECTED_REQUEST,
            format!("this view does not answer to the host '{host}' (give it with --view-host)"),
        );
    }
    let path = req.uri().path().to_string();
    let token = g.token_of(&req);
    let access = g.tokens.access(token.as_deref());
    if path.starts_with("/api/") {
        let Some(access) = access else {
            return refuse(
                StatusCode::UNAUTHORIZED,
                "this view needs its token: open the address that `scentswarm up` or `scentswarm view` printed",
            );
        };
        if req.method() != Method::GET && req.method() != Method::HEAD {
            if !is_json(req.headers()) {
                return refuse(
                    StatusCode::UNSUPPORTED_MEDIA_TYPE,
                    "a request that changes the run must be Content-Type: application/json",
                );
            }
            if let Some(origin) = req.headers().get(header::ORIGIN) {
                let own = format!("http://{host}");
                if origin.to_str().ok() != Some(own.as_str()) {
                    return refuse(
                        StatusCode::FORBIDDEN,
                        format!("a request from another origin ({origin:?}) cannot change the run"),
                    );
                }
            }
        }
        req.extensions_mut().insert(access);
        return next.run(req).await;
    }
    // The page itself: opened with a good token, it leaves the cookie.
    let mut response = next.run(req).await;
    if let (Some(t), Some(_)) = (token, access)
        && !g.tokens.is_none()
        && let Ok(v) = format!("{}={t}; HttpOnly; SameSite=Strict; Path=/", g.cookie_name()).parse()
    {
        response.headers_mut().insert(header::SET_COOKIE, v);
    }
    response
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hosts_tokens_and_their_rights() {
        let g = Guard::new(
            Tokens::new(Some("operator-token-1234"), true),
            8080,
            &["swarm.lab".into()],
        );
        for host in [
            "127.0.0.1:8080",
            "localhost:8080",
            "[::1]:8080",
            "10.1.2.3",
            "SWARM.lab:8080",
            "localhost",
        ] {
            assert!(g.answers_to(host), "{host}");
        }
        for host in [
            "evil.example:8080",
            "evil.example",
            "127.0.0.1.evil.example:8080",
            "",
        ] {
            assert!(!g.answers_to(host), "{host}");
        }
        let look = g.tokens.look_only().expect("a look-only token").to_string();
        assert_eq!(
            g.tokens.access(Some("operator-token-1234")),
            Some(Access::Operator)
        );
        assert_eq!(g.tokens.access(Some(&look)), Some(Access::Look));
        assert_eq!(g.tokens.access(Some("operator-token-1235")), None);
        assert_eq!(g.tokens.access(None), None);
        assert_eq!(Tokens::none().access(None), Some(Access::Operator));
        let observer = Tokens::new(None, false);
        assert_eq!(observer.access(observer.main()), Some(Access::Look));
        assert!(observer.look_only().is_none());
        assert!(Tokens::from_flag(Some("short"), true).is_err());
        assert!(
            Tokens::from_flag(Some("NONE"), true)
                .expect("none")
                .is_none()
        );
        assert_ne!(random_token(), random_token());
        assert_eq!(random_token().len(), 64);
    }

    #[test]
    fn streams_are_counted_and_bounded() {
        let g = Guard::new(Tokens::none(), 1, &[]);
        let slots: Vec<StreamSlot> = (0..MAX_STREAMS).filter_map(|_| g.open_stream()).collect();
        assert_eq!(slots.len(), MAX_STREAMS);
        assert!(g.open_stream().is_none());
        drop(slots);
        assert!(g.open_stream().is_some());
    }
}
