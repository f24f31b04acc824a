//! The viewer's HTTP side (axum): the page's files, compiled into the binary,
//! and a small JSON API. Live: `/api/stream` (server-sent events: `status`,
//! `state`, `frame`), `/api/agent/{id}` (the agent's own state, asked over
//! Zenoh) and `POST /api/faults` (operators only: a put on `ctl/faults`, as
//! `scentswarm fault` does). Replay: `/api/replay` (scene, timeline marks,
//! plots) and `/api/frames?from=K&count=N`. `/api/info` says which. Every
//! request passes [`super::guard`] first.

use super::guard::{self, Access, Guard};
use super::live::Hub;
use super::replay::Replay;
use crate::live::fault;
use axum::extract::{DefaultBodyLimit, Path, Query, State};
use axum::http::{StatusCode, header};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Extension, Router};
use futures_util::stream::{self, Stream};
use scentswarm_model::faults::{FaultFields, FaultKind, FaultSpec};
use scentswarm_model::scenario::VehicleId;
use scentswarm_protocol::keys::{self, RunName};
use scentswarm_protocol::near_miss_m;
use serde::Deserialize;
use serde_json::{Value, json};
use std::convert::Infallible;
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::broadcast::error::RecvError;

/// The page's files: (path, content type, body).
const ASSETS: &[(&str, &str, &str)] = &[
    (
        "/",
        "text/html; charset=utf-8",
        include_str!("../../../view/index.html"),
    ),
    (
        "/style.css",
        "text/css; charset=utf-8",
        include_str!("../../../view/style.css"),
    ),
    (
        "/app.js",
        "text/javascript; charset=utf-8",
        include_str!("../../../view/app.js"),
    ),
    (
        "/draw.js",
        "text/javascript; charset=utf-8",
        include_str!("../../../view/draw.js"),
    ),
    (
        "/plots.js",
        "text/javascript; charset=utf-8",
        include_str!("../../../view/plots.js"),
    ),
    (
        "/panel.js",
        "text/javascript; charset=utf-8",
        include_str!("../../../view/panel.js"),
    ),
    (
        "/sample.js",
        "text/javascript; charset=utf-8",
        include_str!("../../../view/sample.js"),
    ),
    (
        "/favicon.ico",
        "image/svg+xml",
        include_str!("../../../view/favicon.svg"),
    ),
];

/// What the server shows.
#[derive(Debug, Clone)]
pub enum Source {
    /// A live run, over this session.
    Live {
        /// The observer's session.
        session: zenoh::Session,
        /// The run.
        run: RunName,
        /// Its feed.
        hub: Arc<Hub>,
        /// Whether fault controls are offered and taken.
        operator: bool,
    },
    /// A run directory.
    Replay(Arc<Replay>),
}

/// A JSON error with a status code.
fn error(code: StatusCode, message: impl std::fmt::Display) -> Response {
    (code, axum::Json(json!({ "error": message.to_string() }))).into_response()
}

/// The router of the viewer for `source`, behind `guard`.
pub fn router(source: Source, guard: Arc<Guard>) -> Router {
    let mut r = Router::new();
    for &(path, kind, body) in ASSETS {
        r = r.route(
            path,
            get(move || async move { ([(header::CONTENT_TYPE, kind)], body) }),
        );
    }
    r.route("/api/info", get(info))
        .route("/api/stream", get(stream_events))
        .route("/api/agent/{id}", get(agent))
        .route("/api/faults", post(faults))
        .route("/api/replay", get(replay))
        .route("/api/frames", get(frames))
        .with_state(source)
        .layer(Extension(Arc::clone(&guard)))
        .layer(DefaultBodyLimit::max(guard::MAX_BODY_BYTES))
        .layer(axum::middleware::from_fn_with_state(guard, guard::check))
}

async fn info(State(s): State<Source>, Extension(access): Extension<Access>) -> Response {
    match s {
        Source::Live { run, operator, .. } => {
            let operator = operator && access == Access::Operator;
            axum::Json(json!({ "mode": "live", "run": run.to_string(), "operator": operator }))
                .into_response()
        }
        Source::Replay(r) => {
            axum::Json(json!({ "mode": "replay", "run": r.run, "operator": false })).into_response()
        }
    }
}

async fn stream_events(
    State(s): State<Source>,
    Extension(guard): Extension<Arc<Guard>>,
) -> Result<Sse<impl Stream<Item = Result<Event, Infallible>>>, Response> {
    let Source::Live { hub, .. } = s else {
        return Err(error(StatusCode::NOT_FOUND, "a replay has no live stream"));
    };
    let Some(slot) = guard.open_stream() else {
        return Err(error(
            StatusCode::SERVICE_UNAVAILABLE,
            format!(
                "{} event streams are open, the most this view serves; close a page",
                guard::MAX_STREAMS
            ),
        ));
    };
    let (last, rx) = hub.subscribe();
    let first = stream::iter(
        last.into_iter()
            .map(|(n, d)| Ok(Event::default().event(n).data(&*d))),
    );
    // The slot goes with the stream: counted until the page goes away.
    let rest = stream::unfold((rx, slot), |(mut rx, slot)| async move {
        loop {
            match rx.recv().await {
                Ok((n, d)) => return Some((Ok(Event::default().event(n).data(&*d)), (rx, slot))),
                // A slow page skips frames rather than holding the others back.
                Err(RecvError::Lagged(_)) => {}
                Err(RecvError::Closed) => return None,
            }
        }
    });
    Ok(Sse::new(futures_util::StreamExt::chain(first, rest)).keep_alive(KeepAlive::default()))
}

async fn agent(State(s): State<Source>, Path(id): Path<String>) -> Response {
    let Source::Live { session, run, .. } = s else {
        return error(
            StatusCode::NOT_FOUND,
            "agents' states are not recorded in a run directory",
        );
    };
    let Ok(id) = id.parse::<u32>() else {
        return error(
            StatusCode::BAD_REQUEST,
            format!("'{id}' is not a vehicle id"),
        );
    };
    let key = keys::agent_state(&run, VehicleId(id));
    match scentswarm_net::query::get_one::<Value>(&session, &key, Duration::from_secs(1)).await {
        Ok(Some(v)) => axum::Json(v).into_response(),
        Ok(None) => error(
            StatusCode::NOT_FOUND,
            format!("agent {id} does not answer on {key}"),
        ),
        Err(e) => error(StatusCode::BAD_GATEWAY, format!("{e:#}")),
    }
}

/// A fault change asked by the page.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, tag = "action", rename_all = "lowercase")]
enum FaultRequest {
    /// Append a fault from now.
    Add {
        kind: FaultKind,
        #[serde(default)]
        ids: Option<Vec<u32>>,
        #[serde(default)]
        probability: Option<f64>,
        #[serde(default)]
        duration_s: Option<f64>,
    },
    /// Remove every fault.
    Clear,
}

async fn faults(
    State(s): State<Source>,
    Extension(access): Extension<Access>,
    body: axum::body::Bytes,
) -> Response {
    let Source::Live {
        session,
        run,
        operator,
        ..
    } = s
    else {
        return error(StatusCode::NOT_FOUND, "a replay's faults cannot change");
    };
    if !operator {
        return error(
            StatusCode::FORBIDDEN,
            "view only: this viewer has no operator's credentials",
        );
    }
    if access != Access::Operator {
        return error(
            StatusCode::FORBIDDEN,
            "this token may look but not change faults: open the operator's address that `scentswarm up` printed",
        );
    }
    let req: FaultRequest = match serde_json::from_slice(&body) {
        Ok(r) => r,
        Err(e) => return error(StatusCode::BAD_REQUEST, format!("not a fault request: {e}")),
    };
    let done = match req {
        FaultRequest::Clear => fault::clear(&session, &run)
            .await
            .map(|n| format!("cleared {n} faults")),
        FaultRequest::Add {
            kind,
            ids,
            probability,
            duration_s,
        } => {
            let make = |now: f64| {
                FaultSpec::try_from(FaultFields {
                    ids,
                    start_s: now,
                    duration_s,
                    probability,
                    ..FaultFields::of(kind)
                })
                .map_err(|e| anyhow::anyhow!("{}: {}", e.field, e.message))
            };
            fault::add(&session, &run, make)
                .await
                .map(|(i, t)| format!("added fault {i} from t = {t} s"))
        }
    };
    match done {
        Ok(m) => axum::Json(json!({ "ok": m })).into_response(),
        Err(e) => error(StatusCode::UNPROCESSABLE_ENTITY, format!("{e:#}")),
    }
}

async fn replay(State(s): State<Source>) -> Response {
    let Source::Replay(r) = s else {
        return error(StatusCode::NOT_FOUND, "a live run has no replay");
    };
    axum::Json(json!({
        "run": r.run,
        "scene": r.scene,
        "samples": r.len(),
        "near_miss_m": near_miss_m(&r.scene),
        "marks": r.marks,
        "series": r.series,
    }))
    .into_response()
}

/// `?from=K&count=N`.
#[derive(Debug, Deserialize)]
struct Range {
    from: usize,
    count: usize,
}

async fn frames(
    State(s): State<Source>,
    q: Result<Query<Range>, axum::extract::rejection::QueryRejection>,
) -> Response {
    let Source::Replay(r) = s else {
        return error(StatusCode::NOT_FOUND, "a live run has no recorded frames");
    };
    let Ok(Query(q)) = q else {
        return error(StatusCode::BAD_REQUEST, "expected ?from=K&count=N");
    };
    axum::Json(r.frames(q.from, q.count.min(1000))).into_response()
}
