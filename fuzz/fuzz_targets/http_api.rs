//! The HTTP API of `trislide serve`, through the real API (`shared::web::Api`): a method and
//! path chosen by the first byte, the rest the body. What must hold: an answer is 2xx with a JSON body whose
//! numbers are all finite, or 4xx with an `error` string; never 5xx.

#![no_main]

use libfuzzer_sys::fuzz_target;
use trislide_cli::shared::http::{Handled, Request};
use trislide_cli::shared::web::Api;

const ROUTES: [(&str, &str, &str); 6] = [
    ("POST", "/api/ik", "application/json"),
    ("POST", "/api/trajectory", "text/csv"),
    ("GET", "/api/machine", "text/plain"),
    ("POST", "/api/ik", "text/plain"),
    ("GET", "/api/live", "text/plain"),
    ("PUT", "/api/trajectory", "text/csv"),
];

thread_local! {
    static API: Api = Api::new(&trislide::Machine::builtin("paper-optimum").expect("built in"), None);
}

/// Where an answer may hold `null`: a limit with no other leg, a sample the dynamics cannot
/// solve.
const NULLABLE: [&str; 2] = ["other_leg", "efforts_N"];

/// Every number finite, and no `null` but where one belongs (serde_json writes a non-finite
/// number as `null`).
fn finite(v: &serde_json::Value, path: &str) -> Result<(), String> {
    match v {
        serde_json::Value::Null => {
            if NULLABLE.iter().any(|k| path.ends_with(k)) {
                Ok(())
            } else {
                Err(format!("{path}: null"))
            }
        }
        serde_json::Value::Number(n) => {
            if n.as_f64().is_some_and(f64::is_finite) {
                Ok(())
            } else {
                Err(format!("{path}: {n}"))
            }
        }
        serde_json::Value::Array(a) => a
            .iter()
            .enumerate()
            .try_for_each(|(k, x)| finite(x, &format!("{path}[{k}]"))),
        serde_json::Value::Object(o) => o
            .iter()
            .try_for_each(|(k, x)| finite(x, &format!("{path}.{k}"))),
        _ => Ok(()),
    }
}

fuzz_target!(|data: &[u8]| {
    let Some((&which, body)) = data.split_first() else {
        return;
    };
    let (method, path, kind) = ROUTES[usize::from(which) % ROUTES.len()];
    let request = Request {
        method: method.to_owned(),
        path: path.to_owned(),
        headers: vec![("Content-Type".to_owned(), kind.to_owned())],
        body: body.to_vec(),
    };
    let answer = match API.with(|api| api.handle(&request)) {
        Handled::Reply(answer) => answer,
        Handled::Upgrade(..) => panic!("{method} {path}: a WebSocket without its handshake"),
    };
    let (status, bytes) = (answer.status, answer.body);
    assert!(status < 500, "{method} {path}: {status}");
    let value: serde_json::Value = serde_json::from_slice(&bytes).expect("a JSON answer");
    if (200..300).contains(&status) {
        if let Err(e) = finite(&value, "") {
            panic!("{method} {path}: a 2xx answer with a number that is not finite: {e}");
        }
    } else {
        assert!((400..500).contains(&status), "{status}");
        assert!(
            value["error"].is_string(),
            "{method} {path}: {status} without an error: {value}"
        );
    }
});
