//! `[service]` and `[safety]`: as written, then validated; and the command line's `--set` and
//! `--osc-out`, applied to the TOML document before it is read.

use std::net::{SocketAddr, ToSocketAddrs};
use std::time::Duration;

use serde::Deserialize;
use toml::Spanned;

use super::{Check, ConfigError};
use crate::allow::Allow;
use crate::auth::Secret;
use crate::safety::{EstopMode, SafetySettings};

/// `[service]`, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct ServiceSettings {
    /// Where to listen for control messages (e-stop); nowhere by default.
    pub control: Option<SocketAddr>,
    /// Who may send them (the loopback by default).
    pub allow: Allow,
    /// What authenticates a release of the e-stop; without it, only SIGUSR2 releases.
    pub secret: Option<Secret>,
    /// How far an authenticated message's stamp may be from the box's clock (zero: any).
    pub auth_window: Duration,
    /// Outputs are sent at least this often, frames or not.
    pub idle_hz: f64,
    /// Without a terminal: a status line in the log this often (zero: never).
    pub status_every: Duration,
    /// `/rigmap/status` to the OSC outputs once a second.
    pub status_osc: bool,
    /// The Kinect's LED shows the state.
    pub led: bool,
    /// The live view in the browser (`service::web`); off by default.
    pub http: Option<SocketAddr>,
    /// What a browser must show to see the live view: required when `http` listens beyond the
    /// loopback.
    pub http_token: Option<Secret>,
}

impl Default for ServiceSettings {
    fn default() -> ServiceSettings {
        ServiceSettings {
            control: None,
            allow: Allow::loopback(),
            secret: None,
            auth_window: Duration::from_secs(30),
            idle_hz: 30.0,
            status_every: Duration::from_secs(10),
            status_osc: false,
            led: true,
            http: None,
            http_token: None,
        }
    }
}

/// `[service]` as written.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawService {
    pub control: Option<Spanned<String>>,
    pub allow: Option<Spanned<Vec<String>>>,
    /// The shared secret that authenticates a release of the e-stop, inline ...
    pub secret: Option<Spanned<String>>,
    /// ... or in a file (mode 0600 or stricter), relative to the config.
    pub secret_file: Option<Spanned<String>>,
    pub auth_window_s: Option<Spanned<f64>>,
    pub idle_hz: Option<Spanned<f64>>,
    pub status_every_s: Option<Spanned<f64>>,
    pub status_osc: Option<bool>,
    pub led: Option<bool>,
    /// The live view: where it listens (`"127.0.0.1:8080"`), and its access token, inline or
    /// in a file (mode 0600 or stricter).
    pub http: Option<Spanned<String>>,
    pub http_token: Option<Spanned<String>>,
    pub http_token_file: Option<Spanned<String>>,
}

/// `[safety]` as written.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSafety {
    pub lost_after_ms: Option<Spanned<f64>>,
    pub hold_ms: Option<Spanned<f64>>,
    pub stop_ms: Option<Spanned<f64>>,
    pub estop: Option<Spanned<String>>,
}

fn ms(
    v: &Option<Spanned<f64>>,
    key: &str,
    lo: f64,
    hi: f64,
    default_ms: f64,
    check: &Check<'_>,
) -> Result<Duration, ConfigError> {
    match v {
        None => Ok(Duration::from_secs_f64(default_ms / 1000.0)),
        Some(v) if v.get_ref().is_finite() && (lo..=hi).contains(v.get_ref()) => {
            Ok(Duration::from_secs_f64(v.get_ref() / 1000.0))
        }
        Some(v) => Err(check.invalid(
            v.span(),
            key,
            v.get_ref().to_string(),
            format!("must be between {lo} and {hi}"),
        )),
    }
}

/// A secret of at least 16 bytes (shorter ones are guessed).
fn secret_text<T>(
    at: &Spanned<T>,
    key: &str,
    text: &str,
    check: &Check<'_>,
) -> Result<Secret, ConfigError> {
    let text = text.trim();
    if text.len() < 16 {
        return Err(check.invalid(
            at.span(),
            key,
            "(hidden)".into(),
            format!(
                "the secret is {} bytes; use at least 16 (for example: head -c 24 /dev/urandom | base64)",
                text.len()
            ),
        ));
    }
    Ok(Secret::new(text.as_bytes().to_vec()))
}

/// Why a secret file was not read.
#[derive(Debug, thiserror::Error)]
enum SecretFileError {
    #[error("{}: {source}", path.display())]
    Read {
        path: std::path::PathBuf,
        source: std::io::Error,
    },
    #[error("{} has mode {mode:04o}: others could read the secret (chmod 600 it)", path.display())]
    Exposed { path: std::path::PathBuf, mode: u32 },
}

/// A secret file's text, refused if others may read it.
fn read_secret_file(file: &std::path::Path) -> Result<String, SecretFileError> {
    use std::os::unix::fs::PermissionsExt;
    let read = |source| SecretFileError::Read {
        path: file.into(),
        source,
    };
    let meta = std::fs::metadata(file).map_err(read)?;
    let mode = meta.permissions().mode() & 0o777;
    if mode & 0o077 != 0 {
        return Err(SecretFileError::Exposed {
            path: file.into(),
            mode,
        });
    }
    std::fs::read_to_string(file).map_err(read)
}

/// A secret given inline (`KEY`) or in a file (`KEY_file`), not both.
fn inline_or_file(
    inline: &Option<Spanned<String>>,
    file: &Option<Spanned<String>>,
    key: &str,
    config_path: &std::path::Path,
    check: &Check<'_>,
) -> Result<Option<Secret>, ConfigError> {
    let file_key = format!("service.{key}_file");
    match (inline, file) {
        (Some(_), Some(f)) => Err(check.invalid(
            f.span(),
            &file_key,
            format!("{:?}", f.get_ref()),
            format!("give the {key} inline or in a file, not both"),
        )),
        (Some(text), None) => Ok(Some(secret_text(
            text,
            &format!("service.{key}"),
            text.get_ref(),
            check,
        )?)),
        (None, Some(f)) => {
            let base = config_path.parent().unwrap_or(std::path::Path::new("."));
            let path = base.join(f.get_ref());
            let text = read_secret_file(&path).map_err(|why| {
                check.invalid(
                    f.span(),
                    &file_key,
                    format!("{:?}", f.get_ref()),
                    why.to_string(),
                )
            })?;
            Ok(Some(secret_text(f, &file_key, &text, check)?))
        }
        (None, None) => Ok(None),
    }
}

pub fn service(
    raw: &RawService,
    config_path: &std::path::Path,
    check: &Check<'_>,
) -> Result<ServiceSettings, ConfigError> {
    let mut s = ServiceSettings::default();
    if let Some(c) = &raw.control {
        let addr: Option<SocketAddr> = c
            .get_ref()
            .to_socket_addrs()
            .ok()
            .and_then(|mut a| a.next());
        s.control = Some(addr.ok_or_else(|| {
            check.invalid(
                c.span(),
                "service.control",
                format!("{:?}", c.get_ref()),
                "expected an address and port to listen on, such as \"127.0.0.1:7200\"".into(),
            )
        })?);
    }
    if let Some(a) = &raw.allow {
        s.allow = crate::allow::Allow::parse(a.get_ref()).map_err(
            |crate::allow::NotAnAddress(bad)| {
                check.invalid(
                    a.span(),
                    "service.allow",
                    format!("{bad:?}"),
                    "expected hosts or networks, such as [\"127.0.0.1\", \"192.168.1.0/24\"]"
                        .into(),
                )
            },
        )?;
    }
    s.secret = inline_or_file(&raw.secret, &raw.secret_file, "secret", config_path, check)?;
    if let Some(h) = &raw.http {
        let addr: Option<SocketAddr> = h
            .get_ref()
            .to_socket_addrs()
            .ok()
            .and_then(|mut a| a.next());
        s.http = Some(addr.ok_or_else(|| {
            check.invalid(
                h.span(),
                "service.http",
                format!("{:?}", h.get_ref()),
                "expected an address and port to serve the live view on, such as \"127.0.0.1:8080\""
                    .into(),
            )
        })?);
    }
    s.http_token = inline_or_file(
        &raw.http_token,
        &raw.http_token_file,
        "http_token",
        config_path,
        check,
    )?;
    if let (Some(addr), None, Some(h)) = (s.http, &s.http_token, &raw.http)
        && !addr.ip().is_loopback()
    {
        return Err(check.invalid(
            h.span(),
            "service.http",
            format!("{:?}", h.get_ref()),
            "serves the live view beyond this machine, which needs [service] http_token (or http_token_file): anyone who reaches the port would see the show and could stop it".into(),
        ));
    }
    if let Some(w) = &raw.auth_window_s {
        let v = *w.get_ref();
        if !(v.is_finite() && (0.0..=86_400.0).contains(&v)) {
            return Err(check.invalid(
                w.span(),
                "service.auth_window_s",
                v.to_string(),
                "must be between 0 (stamps not checked against the clock) and 86400".into(),
            ));
        }
        s.auth_window = Duration::from_secs_f64(v);
    }
    if let Some(h) = &raw.idle_hz {
        let v = *h.get_ref();
        if !(v.is_finite() && (1.0..=240.0).contains(&v)) {
            return Err(check.invalid(
                h.span(),
                "service.idle_hz",
                v.to_string(),
                "must be between 1 and 240".into(),
            ));
        }
        s.idle_hz = v;
    }
    if let Some(e) = &raw.status_every_s {
        let v = *e.get_ref();
        if !(v.is_finite() && (0.0..=3600.0).contains(&v)) {
            return Err(check.invalid(
                e.span(),
                "service.status_every_s",
                v.to_string(),
                "must be between 0 (never) and 3600".into(),
            ));
        }
        s.status_every = Duration::from_secs_f64(v);
    }
    s.status_osc = raw.status_osc.unwrap_or(false);
    s.led = raw.led.unwrap_or(true);
    Ok(s)
}

pub fn safety(raw: &RawSafety, check: &Check<'_>) -> Result<SafetySettings, ConfigError> {
    let d = SafetySettings::default();
    Ok(SafetySettings {
        lost_after: ms(
            &raw.lost_after_ms,
            "safety.lost_after_ms",
            50.0,
            60_000.0,
            d.lost_after.as_secs_f64() * 1000.0,
            check,
        )?,
        hold: ms(
            &raw.hold_ms,
            "safety.hold_ms",
            0.0,
            600_000.0,
            d.hold.as_secs_f64() * 1000.0,
            check,
        )?,
        stop_within: ms(
            &raw.stop_ms,
            "safety.stop_ms",
            0.0,
            60_000.0,
            d.stop_within.as_secs_f64() * 1000.0,
            check,
        )?,
        estop: match &raw.estop {
            None => d.estop,
            Some(e) => match e.get_ref().as_str() {
                "hold" => EstopMode::Hold,
                "off" => EstopMode::Off,
                other => {
                    return Err(check.invalid(
                        e.span(),
                        "safety.estop",
                        format!("{other:?}"),
                        "expected \"hold\" (servos keep their pulse) or \"off\" (pulses stop)"
                            .into(),
                    ));
                }
            },
        },
    })
}

/// Why `--set` or `--osc-out` could not be applied.
#[derive(Debug, thiserror::Error)]
pub enum OverrideError {
    /// The config is not TOML, so there is nothing to edit.
    #[error("{0}")]
    Toml(String),
    #[error("--set {key}={value}: {why}")]
    Set {
        key: String,
        value: String,
        why: SetError,
    },
    #[error("--osc-out: {0}")]
    OscOut(SetError),
    #[error("--vmc-out: {0}")]
    VmcOut(SetError),
}

/// Why a dotted key names nothing that can be set; `at` is the key as far as it went.
#[derive(Debug, thiserror::Error)]
pub enum SetError {
    #[error("an empty key part")]
    EmptyPart,
    #[error("{at} has {n} tables")]
    NoSuchTable { at: String, n: usize },
    #[error("{at} has {n} values")]
    NoSuchValue { at: String, n: usize },
    #[error("{at} is a table, not a value")]
    TableNotValue { at: String },
    #[error("{at} is a value, not a table")]
    ValueNotTable { at: String },
    #[error("{at} is not an array")]
    NotArray { at: String },
    #[error("{at} is not a table")]
    NotTable { at: String },
    #[error("{at} is not an array of tables")]
    NotArrayOfTables { at: String },
}

/// `--set KEY=VALUE`, `--osc-out HOST:PORT` and `--vmc-out HOST:PORT`, applied to the config's
/// TOML: `KEY` is dotted,
/// numbers index arrays of tables (`output.servo.0.port`); `VALUE` is a TOML value, or else a
/// string. Missing tables are made. The rest of the document, comments and line numbers
/// included, is left as it was.
pub fn apply(
    text: &str,
    sets: &[(String, String)],
    osc_out: &[String],
    vmc_out: &[String],
) -> Result<String, OverrideError> {
    if sets.is_empty() && osc_out.is_empty() && vmc_out.is_empty() {
        return Ok(text.to_string());
    }
    let mut doc: toml_edit::DocumentMut = text
        .parse()
        .map_err(|e: toml_edit::TomlError| OverrideError::Toml(e.message().to_string()))?;
    for (key, value) in sets {
        let v: toml_edit::Value = value
            .parse()
            .unwrap_or_else(|_| toml_edit::Value::from(value.as_str()));
        set(doc.as_item_mut(), key, v).map_err(|why| OverrideError::Set {
            key: key.clone(),
            value: value.clone(),
            why,
        })?;
    }
    for dest in osc_out {
        let mut a = toml_edit::Array::new();
        a.push(dest.as_str());
        push_output(&mut doc, "osc", "destinations", toml_edit::value(a))
            .map_err(OverrideError::OscOut)?;
    }
    for target in vmc_out {
        push_output(&mut doc, "vmc", "target", toml_edit::value(target.as_str()))
            .map_err(OverrideError::VmcOut)?;
    }
    Ok(doc.to_string())
}

/// One `[[output.KIND]]` more, holding `key = value`.
fn push_output(
    doc: &mut toml_edit::DocumentMut,
    kind: &str,
    key: &str,
    value: toml_edit::Item,
) -> Result<(), SetError> {
    let mut t = toml_edit::Table::new();
    t.insert(key, value);
    let output = doc.entry("output").or_insert(toml_edit::table());
    let Some(output) = output.as_table_mut() else {
        return Err(SetError::NotTable {
            at: "output".into(),
        });
    };
    let list = output.entry(kind).or_insert(toml_edit::Item::ArrayOfTables(
        toml_edit::ArrayOfTables::new(),
    ));
    let Some(list) = list.as_array_of_tables_mut() else {
        return Err(SetError::NotArrayOfTables {
            at: format!("output.{kind}"),
        });
    };
    list.push(t);
    Ok(())
}

fn set(root: &mut toml_edit::Item, key: &str, value: toml_edit::Value) -> Result<(), SetError> {
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(SetError::EmptyPart);
    }
    set_item(root, &parts, 0, value)
}

/// Sets `parts[k..]` below `item`, whose own key is `parts[..k]`.
fn set_item(
    item: &mut toml_edit::Item,
    parts: &[&str],
    k: usize,
    value: toml_edit::Value,
) -> Result<(), SetError> {
    let here = if k == 0 {
        "the config".to_string()
    } else {
        parts[..k].join(".")
    };
    let last = k + 1 == parts.len();
    if let Ok(i) = parts[k].parse::<usize>() {
        return match item {
            toml_edit::Item::ArrayOfTables(a) => {
                let n = a.len();
                let t = a.get_mut(i).ok_or(SetError::NoSuchTable {
                    at: here.clone(),
                    n,
                })?;
                if last {
                    return Err(SetError::TableNotValue {
                        at: format!("{here}.{i}"),
                    });
                }
                set_table(t, parts, k + 1, value)
            }
            toml_edit::Item::Value(toml_edit::Value::Array(a)) => {
                let n = a.len();
                let slot = a.get_mut(i).ok_or(SetError::NoSuchValue {
                    at: here.clone(),
                    n,
                })?;
                if !last {
                    return Err(SetError::ValueNotTable {
                        at: format!("{here}.{i}"),
                    });
                }
                *slot = value;
                Ok(())
            }
            _ => Err(SetError::NotArray { at: here }),
        };
    }
    let table = item
        .as_table_like_mut()
        .ok_or(SetError::NotTable { at: here })?;
    set_table(table, parts, k, value)
}

/// Sets `parts[k..]` in `table`.
fn set_table(
    table: &mut dyn toml_edit::TableLike,
    parts: &[&str],
    k: usize,
    value: toml_edit::Value,
) -> Result<(), SetError> {
    if k + 1 == parts.len() {
        // A servo output finds its port one way: `--set output.servo.0.port=/dev/ttyACM1` on
        // one that names it by USB id replaces that, rather than leaving both (an error).
        if parts.len() == 4 && parts[..2] == ["output", "servo"] {
            let replaced: &[&str] = match parts[k] {
                "port" => &["usb", "serial", "interface"],
                "usb" => &["port"],
                _ => &[],
            };
            for key in replaced {
                table.remove(key);
            }
        }
        table.insert(parts[k], toml_edit::Item::Value(value));
        return Ok(());
    }
    if table.get(parts[k]).is_none() {
        table.insert(parts[k], toml_edit::table());
    }
    let item = table.get_mut(parts[k]).expect("just inserted");
    set_item(item, parts, k + 1, value)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn setting_a_servo_port_replaces_its_usb_id_and_the_reverse() {
        let text = "[[output.servo]]\nusb = \"1ffb:008a\"\nserial = \"00123456\"\n";
        let out = apply(
            text,
            &[("output.servo.0.port".into(), "/dev/ttyACM1".into())],
            &[],
            &[],
        )
        .unwrap();
        assert_eq!(out, "[[output.servo]]\nport = \"/dev/ttyACM1\"\n");
        let out = apply(
            &out,
            &[("output.servo.0.usb".into(), "\"1ffb:008a\"".into())],
            &[],
            &[],
        )
        .unwrap();
        assert_eq!(out, "[[output.servo]]\nusb = \"1ffb:008a\"\n");
    }

    #[test]
    fn sets_reach_nested_tables_and_arrays_of_tables() {
        let text = "# keep me\n[source]\nkind = \"demo\"\n\n[[output.servo]]\nport = \"/dev/ttyACM0\" # the Maestro\n";
        let out = apply(
            text,
            &[
                ("output.servo.0.port".into(), "/dev/ttyACM1".into()),
                ("source.kind".into(), "\"osc\"".into()),
                ("source.bind".into(), "0.0.0.0:7110".into()),
                ("safety.hold_ms".into(), "250".into()),
            ],
            &["127.0.0.1:9001".into()],
            &[],
        )
        .unwrap();
        assert!(
            out.starts_with("# keep me\n[source]\nkind = \"osc\"\n"),
            "{out}"
        );
        assert!(out.contains("port = \"/dev/ttyACM1\""), "{out}");
        assert!(out.contains("bind = \"0.0.0.0:7110\""), "{out}");
        assert!(out.contains("[safety]\nhold_ms = 250"), "{out}");
        assert!(
            out.contains("[[output.osc]]\ndestinations = [\"127.0.0.1:9001\"]"),
            "{out}"
        );
        let e = apply(
            text,
            &[("output.servo.3.port".into(), "x".into())],
            &[],
            &[],
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "--set output.servo.3.port=x: output.servo has 1 tables"
        );
        let e = apply(text, &[("source.kind.x".into(), "1".into())], &[], &[]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "--set source.kind.x=1: source.kind is not a table"
        );
    }
}
