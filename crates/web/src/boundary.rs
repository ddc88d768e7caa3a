//! The wasm module's interface to JavaScript: a few exported functions on plain numbers,
//! no imports, no generated glue (so the page needs no `wasm-bindgen` CLI to build).
//!
//! A call is: `p = pmsm_web_request(len)`, write `len` bytes of JSON request at `p` in the
//! module's memory, `n = pmsm_web_call()`, read the `n` bytes of JSON answer at
//! `pmsm_web_answer()` and the `pmsm_web_columns_len()` f64 at `pmsm_web_columns()` (see
//! [`crate::Answer`]). The request is `{"fn": NAME, …}` ([`handle`]).
//!
//! Panics: the target aborts on panic (`catch_unwind` cannot catch anything there), so a
//! panic traps the call. Before it does, the hook installed by the first call stores the
//! message, which the page reads with `pmsm_web_panic()`/`pmsm_web_panic_len()` and shows,
//! and the page then starts a fresh instance of the module: nothing of the trapped one is
//! used again. No input is known to panic (the headless check sends hostile ones); the
//! request `{"fn": "panic"}` panics on purpose, so that the check can test this path.

use std::cell::RefCell;
use std::sync::{Mutex, Once};

use serde::Deserialize;

use crate::{describe, error, export_toml, scenarios, Answer, Engine, Import, Source};
use pmsm_scenario::LocatedError;

/// One request from the page.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Request {
    /// `scenarios`, `describe`, `simulate`, `plot`, `run`, `export_toml` or `panic`.
    #[serde(rename = "fn")]
    function: String,
    #[serde(default)]
    name: String,
    #[serde(default)]
    text: String,
    /// The `--set KEY.PATH=VALUE` overrides.
    #[serde(default)]
    sets: Vec<String>,
    #[serde(default)]
    controller: usize,
    #[serde(default)]
    buckets: usize,
    /// `run`: the ids of the runs the answering engine holds (they are not packed again).
    #[serde(default)]
    held: Vec<String>,
    /// `simulate`: runs made by other instances, packed in the request's numbers.
    #[serde(default)]
    imports: Vec<Import>,
}

/// Answers one request (JSON text; `numbers`: the packed runs its `imports` point into):
/// never panics on any input.
pub fn handle(engine: &mut Engine, request: &[u8], numbers: &[f64]) -> Answer {
    let r: Request = match serde_json::from_slice(request) {
        Ok(r) => r,
        Err(e) => {
            let e = LocatedError::argument(format!("the page's request is not valid: {e}"));
            return Answer::error(&e);
        }
    };
    let text = Answer::text;
    let src = Source { name: &r.name, text: &r.text, sets: &r.sets };
    match r.function.as_str() {
        "scenarios" => text(scenarios()),
        "describe" => text(describe(src)),
        "simulate" => engine.simulate(src, r.controller, r.buckets, &r.imports, numbers),
        "plot" => engine.plot(src, r.controller, r.buckets),
        "run" => engine.run_one(src, r.controller, &r.held),
        "export_toml" => text(export_toml(src)),
        "panic" => panic!("the page asked for a panic (the check of the panic path)"),
        other => text(error(&LocatedError::argument(format!("no function `{other}`")))),
    }
}

/// The last panic's message (empty: none). The hook poisons the lock (it holds it while
/// panicking): readers take it anyway.
static PANIC: Mutex<String> = Mutex::new(String::new());
static HOOK: Once = Once::new();

thread_local! {
    static ENGINE: RefCell<Engine> = RefCell::new(Engine::new());
    static REQUEST: RefCell<Vec<u8>> = const { RefCell::new(Vec::new()) };
    static NUMBERS: RefCell<Vec<f64>> = const { RefCell::new(Vec::new()) };
    static ANSWER: RefCell<Answer> = RefCell::new(Answer::default());
}

// SAFETY (the `unsafe_code` lint counts `no_mangle` as unsafe: an unmangled symbol could
// clash with another of the same name at link time): these are the only unmangled symbols of
// the module, all prefixed `pmsm_web_`, and the module links nothing else that exports any.
// No raw pointer is dereferenced in Rust: JavaScript writes and reads the buffers between
// calls, through the pointers handed out here, while no Rust reference to them is live.
#[allow(unsafe_code)]
mod exports {
    use super::*;

    /// Makes room for a request of `len` bytes and returns where to write it.
    #[unsafe(no_mangle)]
    pub extern "C" fn pmsm_web_request(len: usize) -> *mut u8 {
        REQUEST.with_borrow_mut(|r| {
            r.clear();
            r.resize(len, 0);
            r.as_mut_ptr()
        })
    }

    /// Makes room for `len` f64 of the next request and returns where to write them.
    #[unsafe(no_mangle)]
    pub extern "C" fn pmsm_web_numbers(len: usize) -> *mut f64 {
        NUMBERS.with_borrow_mut(|r| {
            r.clear();
            r.resize(len, 0.0);
            r.as_mut_ptr()
        })
    }

    /// Answers the request written last; returns the answer's length in bytes.
    #[unsafe(no_mangle)]
    pub extern "C" fn pmsm_web_call() -> usize {
        HOOK.call_once(|| {
            std::panic::set_hook(Box::new(|info| {
                let mut m = PANIC.lock().unwrap_or_else(|e| e.into_inner());
                *m = info.to_string();
            }))
        });
        let request = REQUEST.with_borrow_mut(std::mem::take);
        let numbers = NUMBERS.with_borrow_mut(std::mem::take);
        let answer = ENGINE.with_borrow_mut(|e| handle(e, &request, &numbers));
        let n = answer.json.len();
        ANSWER.set(answer);
        n
    }

    /// The answer's JSON text (UTF-8).
    #[unsafe(no_mangle)]
    pub extern "C" fn pmsm_web_answer() -> *const u8 {
        ANSWER.with_borrow(|a| a.json.as_ptr())
    }

    /// The answer's columns.
    #[unsafe(no_mangle)]
    pub extern "C" fn pmsm_web_columns() -> *const f64 {
        ANSWER.with_borrow(|a| a.columns.as_ptr())
    }

    /// How many f64 the answer's columns hold.
    #[unsafe(no_mangle)]
    pub extern "C" fn pmsm_web_columns_len() -> usize {
        ANSWER.with_borrow(|a| a.columns.len())
    }

    /// The last panic's message (UTF-8), valid until the next panic.
    #[unsafe(no_mangle)]
    pub extern "C" fn pmsm_web_panic() -> *const u8 {
        PANIC.lock().unwrap_or_else(|e| e.into_inner()).as_ptr()
    }

    /// The last panic's message length in bytes (0: no panic).
    #[unsafe(no_mangle)]
    pub extern "C" fn pmsm_web_panic_len() -> usize {
        PANIC.lock().unwrap_or_else(|e| e.into_inner()).len()
    }
}
