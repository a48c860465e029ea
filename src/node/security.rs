//! SROS2: the `ROS_SECURITY_*` variables, read as rcl reads them (`rcl/src/rcl/security.c`), and
//! the enclave's files checked before the node's participant exists.
//!
//! - `ROS_SECURITY_ENABLE` exactly `true` turns security on; anything else (or unset) leaves the
//!   node as it was without security.
//! - `ROS_SECURITY_STRATEGY` exactly `Enforce` refuses to start without a valid enclave; anything
//!   else is Permissive: the node starts unsecured, with a warning saying why.
//! - `ROS_SECURITY_KEYSTORE` is the keystore; the enclave's directory is
//!   `<keystore>/enclaves/<enclave>`, with the enclave `ROS_SECURITY_ENCLAVE_OVERRIDE` if set and
//!   not empty, else `--ros-args --enclave`, else the node's fully qualified name. (rcl's default
//!   without `--enclave` is the root enclave `/`; the node's own name is this project's choice:
//!   issue 17.)
//!
//! The files are the ones rmw_dds_common names: `identity_ca.cert.pem`, `cert.pem`, `key.pem`,
//! `permissions_ca.cert.pem`, `governance.p7s`, `permissions.p7s`. [`check_enclave`] reads each
//! and says which one is wrong and why (missing, not PEM, expired, not signed by its CA, a
//! password-protected key); the XML inside the signed documents is rustdds's to judge when the
//! participant is built, and its refusal names the enclave too.

use std::path::{Path, PathBuf};

#[cfg(feature = "security")]
pub use files::check_enclave;

/// `ROS_SECURITY_STRATEGY`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Strategy {
    /// Refuse to start without valid security files.
    Enforce,
    /// Start unsecured (with a warning) when they are not there or not valid.
    Permissive,
}

/// What the node does about DDS security.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Security {
    /// `ROS_SECURITY_ENABLE` is not `true`: no security, as before.
    Off,
    /// Secure, with the enclave in `dir`.
    On {
        /// The enclave's name (`/quarter_car`).
        enclave: String,
        /// `<keystore>/enclaves/<enclave>`.
        dir: PathBuf,
    },
    /// Permissive, and the enclave is unusable: unsecured, and this says why (to log as a warning).
    Unsecured {
        /// Why security is not used.
        reason: String,
    },
}

/// Why security cannot be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SecurityError {
    /// `ROS_SECURITY_KEYSTORE` is unset or empty.
    #[error("ROS_SECURITY_ENABLE is true but ROS_SECURITY_KEYSTORE is not set")]
    NoKeystore,
    /// The enclave's directory does not exist.
    #[error(
        "enclave {enclave:?}: directory {} does not exist (make it with `quarter-car keystore \
         enclave KEYSTORE {enclave}`)", dir.display()
    )]
    NoEnclave {
        /// The enclave.
        enclave: String,
        /// Where it was looked for.
        dir: PathBuf,
    },
    /// This program was built without the `security` cargo feature.
    #[error(
        "ROS_SECURITY_ENABLE is true but quarter-car was built without the `security` feature"
    )]
    NotBuilt,
    /// One of the enclave's files is missing or not valid.
    #[error("{}: {reason}", path.display())]
    BadFile {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
}

/// Decides from the variables (looked up with `var`), the node's fully qualified name and
/// `--enclave`. Under Enforce a problem is an error; under Permissive it is [`Security::Unsecured`].
pub fn decide(
    var: impl Fn(&str) -> Option<String>,
    node_fqn: &str,
    cli_enclave: Option<&str>,
) -> Result<Security, SecurityError> {
    if var("ROS_SECURITY_ENABLE").as_deref() != Some("true") {
        return Ok(Security::Off);
    }
    let strategy = if var("ROS_SECURITY_STRATEGY").as_deref() == Some("Enforce") {
        Strategy::Enforce
    } else {
        Strategy::Permissive
    };
    match find_and_check(&var, node_fqn, cli_enclave) {
        Ok((enclave, dir)) => Ok(Security::On { enclave, dir }),
        Err(e) if strategy == Strategy::Enforce => Err(e),
        Err(e) => Ok(Security::Unsecured {
            reason: e.to_string(),
        }),
    }
}

fn find_and_check(
    var: &impl Fn(&str) -> Option<String>,
    node_fqn: &str,
    cli_enclave: Option<&str>,
) -> Result<(String, PathBuf), SecurityError> {
    let keystore = var("ROS_SECURITY_KEYSTORE")
        .filter(|k| !k.is_empty())
        .ok_or(SecurityError::NoKeystore)?;
    let enclave = var("ROS_SECURITY_ENCLAVE_OVERRIDE")
        .filter(|e| !e.is_empty())
        .or_else(|| cli_enclave.map(str::to_string))
        .unwrap_or_else(|| node_fqn.to_string());
    // As rcl's exact_match_lookup: "/" is the enclaves directory itself.
    let mut dir = Path::new(&keystore).join("enclaves");
    let relative = enclave.trim_start_matches('/');
    if !relative.is_empty() {
        dir.push(relative);
    }
    if !dir.is_dir() {
        return Err(SecurityError::NoEnclave { enclave, dir });
    }
    #[cfg(not(feature = "security"))]
    return Err(SecurityError::NotBuilt);
    #[cfg(feature = "security")]
    {
        check_enclave(&dir)?;
        Ok((enclave, dir))
    }
}

/// The checks of the files, with the openssl crate (the `security` feature).
#[cfg(feature = "security")]
mod files {
    use std::path::Path;

    use openssl::{
        asn1::Asn1Time,
        pkcs7::{Pkcs7, Pkcs7Flags},
        pkey::PKey,
        stack::Stack,
        x509::{store::X509StoreBuilder, X509},
    };

    use super::SecurityError;

    /// Reads the enclave's six files and checks what can be checked without DDS: each is there and
    /// parses, the certificates are within their validity, the identity certificate is signed by the
    /// identity CA and matches the (unencrypted) key, the two documents are signed by the permissions
    /// CA.
    pub fn check_enclave(dir: &Path) -> Result<(), SecurityError> {
        let identity_ca = read_cert(&dir.join("identity_ca.cert.pem"), "identity CA")?;
        let cert_path = dir.join("cert.pem");
        let cert = read_cert(&cert_path, "identity")?;
        let ca_key = identity_ca.public_key().map_err(bad(&cert_path))?;
        let signed_by_ca = cert.verify(&ca_key).unwrap_or(false);
        if !signed_by_ca {
            return Err(SecurityError::BadFile {
                path: cert_path,
                reason: "not signed by the identity CA in identity_ca.cert.pem".into(),
            });
        }
        let key_path = dir.join("key.pem");
        let pem = read(&key_path)?;
        if pem.windows(9).any(|w| w == b"ENCRYPTED") {
            return Err(SecurityError::BadFile {
                path: key_path,
                reason: "the private key is password-protected; ROS 2 keystores hold unencrypted \
                         keys (protect the file by its permissions instead)"
                    .into(),
            });
        }
        let key = PKey::private_key_from_pem(&pem).map_err(|e| SecurityError::BadFile {
            path: key_path.clone(),
            reason: format!("not a PEM private key ({})", first_error(&e)),
        })?;
        let cert_key = cert.public_key().map_err(bad(&cert_path))?;
        if !key.public_eq(&cert_key) {
            return Err(SecurityError::BadFile {
                path: key_path,
                reason: "this key does not belong to the certificate in cert.pem".into(),
            });
        }
        let permissions_ca = read_cert(&dir.join("permissions_ca.cert.pem"), "permissions CA")?;
        for doc in ["governance.p7s", "permissions.p7s"] {
            check_signed(&dir.join(doc), &permissions_ca)?;
        }
        Ok(())
    }

    fn bad(path: &Path) -> impl FnOnce(openssl::error::ErrorStack) -> SecurityError + '_ {
        move |e| SecurityError::BadFile {
            path: path.to_path_buf(),
            reason: first_error(&e),
        }
    }

    fn first_error(e: &openssl::error::ErrorStack) -> String {
        e.errors()
            .first()
            .and_then(|x| x.reason().map(str::to_string))
            .unwrap_or_else(|| e.to_string())
    }

    fn read(path: &Path) -> Result<Vec<u8>, SecurityError> {
        std::fs::read(path).map_err(|e| SecurityError::BadFile {
            path: path.to_path_buf(),
            reason: if e.kind() == std::io::ErrorKind::NotFound {
                "missing".into()
            } else {
                e.to_string()
            },
        })
    }

    fn read_cert(path: &Path, what: &str) -> Result<X509, SecurityError> {
        let pem = read(path)?;
        let cert = X509::from_pem(&pem).map_err(|e| SecurityError::BadFile {
            path: path.to_path_buf(),
            reason: format!("not a PEM {what} certificate ({})", first_error(&e)),
        })?;
        let now = Asn1Time::days_from_now(0).map_err(bad(path))?;
        if cert.not_after() < now {
            return Err(SecurityError::BadFile {
                path: path.to_path_buf(),
                reason: format!("the {what} certificate expired on {}", cert.not_after()),
            });
        }
        if cert.not_before() > now {
            return Err(SecurityError::BadFile {
                path: path.to_path_buf(),
                reason: format!(
                    "the {what} certificate is not valid before {}",
                    cert.not_before()
                ),
            });
        }
        Ok(cert)
    }

    /// An S/MIME document signed by `ca` (the form sros2 writes).
    fn check_signed(path: &Path, ca: &X509) -> Result<(), SecurityError> {
        let bytes = read(path)?;
        let (p7, content) = Pkcs7::from_smime(&bytes).map_err(|e| SecurityError::BadFile {
            path: path.to_path_buf(),
            reason: format!("not an S/MIME signed document ({})", first_error(&e)),
        })?;
        let mut store = X509StoreBuilder::new().map_err(bad(path))?;
        store.add_cert(ca.clone()).map_err(bad(path))?;
        let store = store.build();
        let certs = Stack::new().map_err(bad(path))?;
        p7.verify(&certs, &store, content.as_deref(), None, Pkcs7Flags::TEXT)
            .map_err(|e| SecurityError::BadFile {
                path: path.to_path_buf(),
                reason: format!(
                    "its signature does not verify against the permissions CA in \
                 permissions_ca.cert.pem ({})",
                    first_error(&e)
                ),
            })
    }
}

/// Why [`configure`] refuses to build the participant.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ConfigureError {
    /// Under Enforce, the enclave is not usable.
    #[error("DDS security (ROS_SECURITY_STRATEGY=Enforce): {0}")]
    Enforced(#[source] SecurityError),
    /// Security is on, and this program was built without it.
    #[error("{}", SecurityError::NotBuilt)]
    NotBuilt,
}

/// Applies the variables to the participant about to be built: DDS Security with the enclave's
/// files, or nothing (logging why under Permissive). An error under Enforce, before any traffic.
pub fn configure(
    builder: rustdds::DomainParticipantBuilder,
    node_fqn: &str,
    cli_enclave: Option<&str>,
) -> Result<rustdds::DomainParticipantBuilder, ConfigureError> {
    let decided = decide(|k| std::env::var(k).ok(), node_fqn, cli_enclave)
        .map_err(ConfigureError::Enforced)?;
    match decided {
        Security::Off => {
            if let Some(e) = cli_enclave {
                log::warn!(
                    "{node_fqn}: --enclave {e}: ROS_SECURITY_ENABLE is not true, so the node runs \
                     without DDS security and the enclave is unused"
                );
            }
            Ok(builder)
        }
        Security::Unsecured { reason } => {
            log::warn!(
                "{node_fqn}: DDS security is NOT used (ROS_SECURITY_STRATEGY is not Enforce): \
                 {reason}"
            );
            Ok(builder)
        }
        #[cfg(not(feature = "security"))]
        Security::On { .. } => Err(ConfigureError::NotBuilt),
        #[cfg(feature = "security")]
        Security::On { enclave, dir } => {
            log::info!(
                "{node_fqn}: DDS security on, enclave {enclave} ({})",
                dir.display()
            );
            // Keys in ROS 2 keystores are not encrypted (check_enclave refuses one that is).
            let files = rustdds::DomainParticipantSecurityConfigFiles::with_ros_default_names(
                &dir,
                String::new(),
            );
            Ok(builder.builtin_security(files))
        }
    }
}

/// The remote participants DDS Security refused, each logged once: rustdds reports every failed
/// authentication and access check (`DomainParticipantStatusEvent::SecurityRefused`,
/// vendor/rustdds/PATCHED.md change 6), again each time a peer retries.
pub struct RefusedParticipants {
    listener: rustdds::DomainParticipantStatusListener,
    /// The GUID prefixes already logged (rustdds's form: 24 hex digits).
    logged: std::collections::BTreeSet<String>,
}

impl RefusedParticipants {
    /// Takes over the participant's status events (nothing else in the node reads them).
    pub fn new(participant: &rustdds::DomainParticipant) -> Self {
        Self {
            listener: participant.status_listener(),
            logged: std::collections::BTreeSet::new(),
        }
    }

    /// One line for each participant refused since the last call and never logged before: its
    /// GUID prefix as Fast DDS prints it (`01.0f.....`) and the first reason rustdds gave. The
    /// other status events are dropped.
    pub fn take_new(&mut self) -> Vec<String> {
        use rustdds::StatusEvented as _;
        let mut lines = Vec::new();
        while let Some(event) = self.listener.try_recv_status() {
            #[cfg(feature = "security")]
            if let rustdds::DomainParticipantStatusEvent::SecurityRefused {
                participant,
                reason,
            } = event
            {
                let prefix = format!("{participant:?}");
                if self.logged.insert(prefix.clone()) {
                    lines.push(format!(
                        "DDS security refused participant {}: {reason}",
                        dotted(&prefix)
                    ));
                }
            }
            #[cfg(not(feature = "security"))]
            let _ = event;
        }
        lines
    }
}

/// `0102...` as `01.02....`: a GUID prefix the way Fast DDS and Cyclone print it.
fn dotted(hex: &str) -> String {
    let bytes: Vec<&str> = (0..hex.len() / 2).map(|i| &hex[2 * i..2 * i + 2]).collect();
    bytes.join(".")
}

#[cfg(all(test, feature = "security"))]
mod tests {
    use super::*;
    use crate::keystore::{self, Role};
    use openssl::pkey::PKey;
    use std::collections::HashMap;

    fn env(pairs: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
        let m: HashMap<String, String> = pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        move |k| m.get(k).cloned()
    }

    fn keystore() -> tempfile::TempDir {
        let d = tempfile::tempdir().unwrap();
        keystore::create(d.path(), 0).unwrap();
        keystore::create_enclave(d.path(), "/quarter_car", &Role::Node, 0).unwrap();
        d
    }

    #[test]
    fn unset_or_not_exactly_true_is_off() {
        assert_eq!(decide(env(&[]), "/quarter_car", None), Ok(Security::Off));
        for v in ["1", "True", "TRUE", "yes", ""] {
            let e = env(&[
                ("ROS_SECURITY_ENABLE", v),
                ("ROS_SECURITY_STRATEGY", "Enforce"),
            ]);
            assert_eq!(decide(e, "/quarter_car", None), Ok(Security::Off), "{v:?}");
        }
    }

    #[test]
    fn a_made_enclave_is_valid_and_found_by_the_node_name() {
        let ks = keystore();
        let k = ks.path().to_str().unwrap();
        let e = env(&[
            ("ROS_SECURITY_ENABLE", "true"),
            ("ROS_SECURITY_STRATEGY", "Enforce"),
            ("ROS_SECURITY_KEYSTORE", k),
        ]);
        assert_eq!(
            decide(e, "/quarter_car", None),
            Ok(Security::On {
                enclave: "/quarter_car".into(),
                dir: ks.path().join("enclaves/quarter_car")
            })
        );
    }

    #[test]
    fn override_beats_the_enclave_option_which_beats_the_node_name() {
        let ks = keystore();
        let k = ks.path().to_str().unwrap();
        keystore::create_enclave(ks.path(), "/other", &Role::Node, 0).unwrap();
        let base = [
            ("ROS_SECURITY_ENABLE", "true"),
            ("ROS_SECURITY_STRATEGY", "Enforce"),
            ("ROS_SECURITY_KEYSTORE", k),
        ];
        let on = |enclave: &str| match decide(env(&base), "/nope", Some(enclave)) {
            Ok(Security::On { enclave, .. }) => enclave,
            other => panic!("{other:?}"),
        };
        assert_eq!(on("/other"), "/other");
        let mut with_override = base.to_vec();
        with_override.push(("ROS_SECURITY_ENCLAVE_OVERRIDE", "/quarter_car"));
        match decide(env(&with_override), "/nope", Some("/other")) {
            Ok(Security::On { enclave, .. }) => assert_eq!(enclave, "/quarter_car"),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn enforce_names_the_problem_and_permissive_falls_back() {
        let ks = keystore();
        let k = ks.path().to_str().unwrap();
        let enforce = env(&[
            ("ROS_SECURITY_ENABLE", "true"),
            ("ROS_SECURITY_STRATEGY", "Enforce"),
            ("ROS_SECURITY_KEYSTORE", k),
        ]);
        let err = decide(enforce, "/car9/quarter_car", None).unwrap_err();
        assert!(matches!(err, SecurityError::NoEnclave { .. }), "{err}");
        assert!(err.to_string().contains("car9/quarter_car"), "{err}");
        let permissive = env(&[
            ("ROS_SECURITY_ENABLE", "true"),
            ("ROS_SECURITY_KEYSTORE", k),
        ]);
        match decide(permissive, "/car9/quarter_car", None) {
            Ok(Security::Unsecured { reason }) => assert!(reason.contains("does not exist")),
            other => panic!("{other:?}"),
        }
        let no_keystore = env(&[
            ("ROS_SECURITY_ENABLE", "true"),
            ("ROS_SECURITY_STRATEGY", "Enforce"),
        ]);
        assert_eq!(
            decide(no_keystore, "/quarter_car", None),
            Err(SecurityError::NoKeystore)
        );
    }

    /// Checks the enclave after `spoil` has changed it; the reason for the named file.
    fn problem(spoil: impl FnOnce(&Path)) -> (String, String) {
        let ks = keystore();
        let dir = ks.path().join("enclaves/quarter_car");
        spoil(&dir);
        match check_enclave(&dir) {
            Err(SecurityError::BadFile { path, reason }) => (
                path.file_name().unwrap().to_string_lossy().into_owned(),
                reason,
            ),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn each_bad_file_is_named_with_its_reason() {
        let (f, r) = problem(|d| std::fs::remove_file(d.join("cert.pem")).unwrap());
        assert_eq!((f.as_str(), r.as_str()), ("cert.pem", "missing"));

        let (f, r) = problem(|d| std::fs::write(d.join("cert.pem"), "garbage").unwrap());
        assert_eq!(f, "cert.pem");
        assert!(r.starts_with("not a PEM identity certificate"), "{r}");

        // A certificate from another keystore's CA.
        let (f, r) = problem(|d| {
            let other = keystore();
            std::fs::copy(
                other.path().join("enclaves/quarter_car/cert.pem"),
                d.join("cert.pem"),
            )
            .unwrap();
        });
        assert_eq!(f, "cert.pem");
        assert!(r.contains("not signed by the identity CA"), "{r}");

        // Permissions signed by another keystore's permissions CA.
        let (f, r) = problem(|d| {
            let other = keystore();
            std::fs::copy(
                other.path().join("enclaves/quarter_car/permissions.p7s"),
                d.join("permissions.p7s"),
            )
            .unwrap();
        });
        assert_eq!(f, "permissions.p7s");
        assert!(
            r.contains("does not verify against the permissions CA"),
            "{r}"
        );

        // A permissions document changed after signing.
        let (f, r) = problem(|d| {
            let p = d.join("permissions.p7s");
            let s = std::fs::read_to_string(&p).unwrap();
            std::fs::write(&p, s.replacen("<default>DENY", "<default>ALLOW", 1)).unwrap();
        });
        assert_eq!(f, "permissions.p7s");
        assert!(r.contains("does not verify"), "{r}");

        let (f, r) = problem(|d| {
            let key =
                PKey::private_key_from_pem(&std::fs::read(d.join("key.pem")).unwrap()).unwrap();
            let pem = key
                .private_key_to_pem_pkcs8_passphrase(
                    openssl::symm::Cipher::aes_256_cbc(),
                    b"secret",
                )
                .unwrap();
            std::fs::write(d.join("key.pem"), pem).unwrap();
        });
        assert_eq!(f, "key.pem");
        assert!(r.contains("password-protected"), "{r}");

        // An expired certificate (signed by the right CA, for the right key).
        let (f, r) = problem(|d| {
            use openssl::{asn1::Asn1Time, hash::MessageDigest, x509::X509};
            let ks = d.parent().unwrap().parent().unwrap();
            let ca_key = std::fs::read(ks.join("private/identity_ca.key.pem")).unwrap();
            let ca_key = PKey::private_key_from_pem(&ca_key).unwrap();
            let old = X509::from_pem(&std::fs::read(d.join("cert.pem")).unwrap()).unwrap();
            let mut b = openssl::x509::X509Builder::new().unwrap();
            b.set_version(2).unwrap();
            b.set_subject_name(old.subject_name()).unwrap();
            b.set_issuer_name(old.issuer_name()).unwrap();
            b.set_pubkey(&old.public_key().unwrap()).unwrap();
            b.set_not_before(&Asn1Time::from_unix(1_600_000_000).unwrap())
                .unwrap();
            b.set_not_after(&Asn1Time::from_unix(1_700_000_000).unwrap())
                .unwrap();
            b.sign(&ca_key, MessageDigest::sha256()).unwrap();
            std::fs::write(d.join("cert.pem"), b.build().to_pem().unwrap()).unwrap();
        });
        assert_eq!(f, "cert.pem");
        assert!(r.contains("identity certificate expired on Nov 14"), "{r}");

        let (f, r) = problem(|d| std::fs::write(d.join("governance.p7s"), "<dds/>").unwrap());
        assert_eq!(f, "governance.p7s");
        assert!(r.starts_with("not an S/MIME signed document"), "{r}");
    }
}
