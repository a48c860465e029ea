//! SROS2 keystores: the directory layout `ros2 security create_keystore` and `create_enclave`
//! write, made here with the openssl crate so that a user needs neither `sros2` (on neither PyPI
//! nor Debian) nor shell scripts calling `openssl`.
//!
//! A keystore is
//! ```text
//! DIR/public/{ca,identity_ca,permissions_ca}.cert.pem   one CA (the two roles link to it)
//! DIR/private/{ca,identity_ca,permissions_ca}.key.pem
//! DIR/enclaves/governance.{xml,p7s}                     signed by the permissions CA
//! DIR/enclaves/<enclave path>/                          one per enclave:
//!     identity_ca.cert.pem, permissions_ca.cert.pem, governance.p7s   (links, as sros2 makes)
//!     cert.pem, key.pem                                 the enclave's identity (CN=<path>)
//!     permissions.{xml,p7s}                             what it may publish and subscribe
//! ```
//! Keys are ECDSA P-256 (DDS Security 9.3.1, as sros2), certificates SHA-256 signed and valid for
//! ten years, documents S/MIME signed (detached, text/plain) as sros2 signs them. The governance
//! is sros2's default: no unauthenticated participants, join access control, discovery and
//! liveliness encrypted, RTPS messages signed, and every topic access controlled with its data and
//! metadata encrypted.
//!
//! Permissions ([`Role`]): the node's enclave may publish and subscribe exactly the DDS topics
//! the node has ([`node_topics`]); a reader's enclave may only read the node's state (and have the
//! topics every ROS 2 node has: its discovery info, log and parameter events, its own parameter
//! services); a driver's may also publish the node's road and call its parameter services
//! ([`driver_topics`]).

use std::{
    fmt::Write as _,
    fs,
    path::{Path, PathBuf},
    time::{SystemTime, UNIX_EPOCH},
};

use openssl::{
    asn1::Asn1Time,
    bn::{BigNum, MsbOption},
    ec::{EcGroup, EcKey},
    hash::MessageDigest,
    nid::Nid,
    pkcs7::{Pkcs7, Pkcs7Flags},
    pkey::{PKey, Private},
    stack::Stack,
    x509::{extension::BasicConstraints, X509Builder, X509NameBuilder, X509},
};

/// Validity of every certificate and permissions grant made here [days] (sros2's figure).
pub const VALIDITY_DAYS: u32 = 3650;

/// The common name of the keystore's CA (sros2's).
const CA_COMMON_NAME: &str = "sros2CA";

/// What can go wrong making a keystore or an enclave.
#[derive(Debug, thiserror::Error)]
pub enum KeystoreError {
    /// A file or directory could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// An OpenSSL operation failed.
    #[error("{what}: {source}")]
    Crypto {
        /// What was being done.
        what: String,
        /// OpenSSL's errors.
        source: openssl::error::ErrorStack,
    },
    /// `create` on a directory that already holds a keystore.
    #[error("{0} already holds a keystore (public/ca.cert.pem exists); not overwritten")]
    Exists(PathBuf),
    /// `enclave` on a directory that is not a keystore.
    #[error("{0} is not a keystore (no public/ca.cert.pem; make one with `keystore create`)")]
    NotAKeystore(PathBuf),
    /// An enclave path that is not an absolute ROS name.
    #[error(
        "enclave path {0:?} is not valid: it must be absolute (`/quarter_car`), with tokens of \
         letters, digits and underscores, not starting with a digit"
    )]
    BadEnclave(String),
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> KeystoreError + '_ {
    move |source| KeystoreError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn crypto(what: &str) -> impl FnOnce(openssl::error::ErrorStack) -> KeystoreError + '_ {
    move |source| KeystoreError::Crypto {
        what: what.to_string(),
        source,
    }
}

/// What an enclave may do.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Role {
    /// The quarter-car node whose fully qualified name is the enclave path: exactly its topics.
    Node,
    /// A peer that may only read the state of the node named here (fully qualified).
    StateReader {
        /// The node's fully qualified name (`/quarter_car`).
        node: String,
    },
    /// A peer that drives the node named here: reads its state, publishes its road and calls
    /// its parameter services (get, set, list, describe), nothing else of it.
    Driver {
        /// The node's fully qualified name (`/quarter_car`).
        node: String,
    },
}

/// The DDS topics a participant may publish and subscribe.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct TopicGrant {
    /// DDS topic names (`rt/...`, `rq/...Request`, `rr/...Reply`, `ros_discovery_info`).
    pub publish: Vec<String>,
    /// DDS topic names.
    pub subscribe: Vec<String>,
}

/// Services the node serves, private names (each in both service mappings, which share the DDS
/// topic names): the `rcl_interfaces` parameter services below and these `simulation_interfaces` ones.
const SIMULATION_SERVICES: [&str; 5] = [
    "get_simulator_features",
    "get_simulation_state",
    "set_simulation_state",
    "reset_simulation",
    "step_simulation",
];

/// The `rcl_interfaces` parameter services: the node serves them, a [`Role::Driver`] may call
/// them.
const PARAMETER_SERVICES: [&str; 6] = [
    "describe_parameters",
    "get_parameter_types",
    "get_parameters",
    "list_parameters",
    "set_parameters",
    "set_parameters_atomically",
];

/// The services of the node's action `~/simulate_steps`.
const ACTION_SERVICES: [&str; 3] = ["send_goal", "cancel_goal", "get_result"];

/// The DDS topics of the quarter-car node with fully qualified name `fqn` (`/quarter_car`,
/// `/car1/quarter_car`) and the default topic names: what it publishes and subscribes, services
/// and the action included. tests/security.rs checks this against what a running node announces.
pub fn node_topics(fqn: &str) -> TopicGrant {
    let mut g = TopicGrant::default();
    let private = |n: &str| format!("rt{fqn}/{n}");
    g.publish.push(private("state"));
    for n in ["road_profile", "suspension_params", "actuator_command"] {
        g.subscribe.push(private(n));
    }
    g.subscribe.push("rt/clock".into());
    for n in ["rt/diagnostics", "rt/parameter_events", "rt/rosout"] {
        g.publish.push(n.into());
    }
    for s in PARAMETER_SERVICES.iter().chain(&SIMULATION_SERVICES) {
        g.subscribe.push(format!("rq{fqn}/{s}Request"));
        g.publish.push(format!("rr{fqn}/{s}Reply"));
    }
    for s in ACTION_SERVICES {
        g.subscribe
            .push(format!("rq{fqn}/simulate_steps/_action/{s}Request"));
        g.publish
            .push(format!("rr{fqn}/simulate_steps/_action/{s}Reply"));
    }
    for t in ["feedback", "status"] {
        g.publish
            .push(format!("rt{fqn}/simulate_steps/_action/{t}"));
    }
    ros_node_builtins(&mut g);
    g.publish.sort();
    g.subscribe.sort();
    g
}

/// What every ROS 2 node's participant has: the graph's discovery topic, both ways.
fn ros_node_builtins(g: &mut TopicGrant) {
    g.publish.push("ros_discovery_info".into());
    g.subscribe.push("ros_discovery_info".into());
}

/// A peer (enclave `peer`) that may read `node`'s state and nothing else of it; it may have the
/// topics a ROS 2 node makes for itself (log, parameter events, its own parameter services).
pub fn state_reader_topics(peer: &str, node: &str) -> TopicGrant {
    let mut g = TopicGrant::default();
    g.subscribe.push(format!("rt{node}/state"));
    g.publish.push("rt/rosout".into());
    g.publish.push("rt/parameter_events".into());
    g.subscribe.push(format!("rq{peer}/*"));
    g.publish.push(format!("rr{peer}/*"));
    ros_node_builtins(&mut g);
    g.publish.sort();
    g.subscribe.sort();
    g
}

/// A peer (enclave `peer`) that drives `node`: what a state reader may, plus writing the node's
/// road and calling its parameter services (requests published, replies subscribed).
pub fn driver_topics(peer: &str, node: &str) -> TopicGrant {
    let mut g = state_reader_topics(peer, node);
    g.publish.push(format!("rt{node}/road_profile"));
    for s in PARAMETER_SERVICES {
        g.publish.push(format!("rq{node}/{s}Request"));
        g.subscribe.push(format!("rr{node}/{s}Reply"));
    }
    g.publish.sort();
    g.subscribe.sort();
    g
}

/// Checks an enclave path as sros2 does (a valid absolute ROS namespace).
pub fn check_enclave_path(path: &str) -> Result<(), KeystoreError> {
    let bad = || KeystoreError::BadEnclave(path.to_string());
    let rest = path.strip_prefix('/').ok_or_else(bad)?;
    if rest.is_empty() {
        return Ok(()); // "/", the root enclave
    }
    for token in rest.split('/') {
        let first_ok = token
            .chars()
            .next()
            .is_some_and(|c| c.is_ascii_alphabetic() || c == '_');
        if !first_ok || !token.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(bad());
        }
    }
    Ok(())
}

/// The directory of enclave `enclave` in keystore `keystore` (as rcl finds it).
pub fn enclave_dir(keystore: &Path, enclave: &str) -> PathBuf {
    let rest = enclave.trim_start_matches('/');
    let base = keystore.join("enclaves");
    if rest.is_empty() {
        base
    } else {
        base.join(rest)
    }
}

/// Makes a keystore in `dir` (created if missing) for ROS domain `domain_id`: the CA, its two
/// roles and the signed governance. Refuses a directory that already holds one.
pub fn create(dir: &Path, domain_id: u16) -> Result<(), KeystoreError> {
    let ca_cert_path = dir.join("public/ca.cert.pem");
    if ca_cert_path.exists() {
        return Err(KeystoreError::Exists(dir.to_path_buf()));
    }
    for sub in ["public", "private", "enclaves"] {
        let p = dir.join(sub);
        fs::create_dir_all(&p).map_err(io(&p))?;
    }
    let key = new_key()?;
    let mut name = X509NameBuilder::new().map_err(crypto("certificate name"))?;
    name.append_entry_by_nid(Nid::COMMONNAME, CA_COMMON_NAME)
        .map_err(crypto("certificate name"))?;
    let name = name.build();
    let cert = build_cert(&name, &name, &key, &key, true)?;
    write_private(&dir.join("private/ca.key.pem"), &key_pem(&key)?)?;
    write(&ca_cert_path, &cert_pem(&cert)?)?;
    for role in ["identity_ca", "permissions_ca"] {
        symlink(
            Path::new("ca.cert.pem"),
            &dir.join(format!("public/{role}.cert.pem")),
        )?;
        symlink(
            Path::new("ca.key.pem"),
            &dir.join(format!("private/{role}.key.pem")),
        )?;
    }
    let gov_xml = governance_xml(domain_id);
    write(&dir.join("enclaves/governance.xml"), gov_xml.as_bytes())?;
    let signed = smime_sign(&cert, &key, gov_xml.as_bytes())?;
    write(&dir.join("enclaves/governance.p7s"), &signed)?;
    Ok(())
}

/// Makes enclave `enclave` (an absolute path, `/quarter_car`) in keystore `dir` for domain
/// `domain_id`: its key, its certificate signed by the identity CA and its permissions for `role`
/// signed by the permissions CA. An existing enclave's files are replaced.
pub fn create_enclave(
    dir: &Path,
    enclave: &str,
    role: &Role,
    domain_id: u16,
) -> Result<PathBuf, KeystoreError> {
    check_enclave_path(enclave)?;
    if let Role::StateReader { node } | Role::Driver { node } = role {
        check_enclave_path(node)?;
    }
    if !dir.join("public/ca.cert.pem").exists() {
        return Err(KeystoreError::NotAKeystore(dir.to_path_buf()));
    }
    let ed = enclave_dir(dir, enclave);
    fs::create_dir_all(&ed).map_err(io(&ed))?;
    let to_root = relative_to_keystore(dir, &ed);
    for f in ["identity_ca.cert.pem", "permissions_ca.cert.pem"] {
        symlink(&to_root.join("public").join(f), &ed.join(f))?;
    }
    symlink(
        &to_root.join("enclaves/governance.p7s"),
        &ed.join("governance.p7s"),
    )?;

    let id_ca = read_cert(&dir.join("public/identity_ca.cert.pem"))?;
    let id_ca_key = read_key(&dir.join("private/identity_ca.key.pem"))?;
    let key = new_key()?;
    let mut name = X509NameBuilder::new().map_err(crypto("certificate name"))?;
    name.append_entry_by_nid(Nid::COMMONNAME, enclave)
        .map_err(crypto("certificate name"))?;
    let name = name.build();
    let cert = build_cert(&name, id_ca.subject_name(), &key, &id_ca_key, false)?;
    write_private(&ed.join("key.pem"), &key_pem(&key)?)?;
    write(&ed.join("cert.pem"), &cert_pem(&cert)?)?;

    let grant = match role {
        Role::Node => node_topics(enclave),
        Role::StateReader { node } => state_reader_topics(enclave, node),
        Role::Driver { node } => driver_topics(enclave, node),
    };
    let perm_xml = permissions_xml(enclave, domain_id, &grant, SystemTime::now());
    write(&ed.join("permissions.xml"), perm_xml.as_bytes())?;
    let signed = sign_with_permissions_ca(dir, perm_xml.as_bytes())?;
    write(&ed.join("permissions.p7s"), &signed)?;
    Ok(ed)
}

/// `document` (a governance or permissions XML) signed by keystore `dir`'s permissions CA, as
/// S/MIME: what to write to a `.p7s` after editing the XML by hand.
pub fn sign_with_permissions_ca(dir: &Path, document: &[u8]) -> Result<Vec<u8>, KeystoreError> {
    let perm_ca = read_cert(&dir.join("public/permissions_ca.cert.pem"))?;
    let perm_ca_key = read_key(&dir.join("private/permissions_ca.key.pem"))?;
    smime_sign(&perm_ca, &perm_ca_key, document)
}

/// `../..` from an enclave directory back up to the keystore root, for relative links.
fn relative_to_keystore(keystore: &Path, enclave_dir: &Path) -> PathBuf {
    let depth = enclave_dir
        .strip_prefix(keystore)
        .map(|p| p.components().count())
        .unwrap_or(0);
    (0..depth).map(|_| "..").collect()
}

/// sros2's default governance for one domain.
pub fn governance_xml(domain_id: u16) -> String {
    format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains>
        <id>{domain_id}</id>
      </domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>SIGN</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
"#
    )
}

/// The permissions document of enclave `enclave`: one grant for subject `CN=<enclave>`, valid
/// from `now` for [`VALIDITY_DAYS`], allowing `grant` on `domain_id`, denying everything else.
pub fn permissions_xml(
    enclave: &str,
    domain_id: u16,
    grant: &TopicGrant,
    now: SystemTime,
) -> String {
    let secs = now.duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs());
    let not_before = xml_datetime(secs);
    let not_after = xml_datetime(secs + u64::from(VALIDITY_DAYS) * 86_400);
    let topics = |names: &[String]| {
        let mut s = String::new();
        for n in names {
            let _ = writeln!(s, "            <topic>{n}</topic>");
        }
        s
    };
    format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="{enclave}">
      <subject_name>CN={enclave}</subject_name>
      <validity>
        <not_before>{not_before}</not_before>
        <not_after>{not_after}</not_after>
      </validity>
      <allow_rule>
        <domains>
          <id>{domain_id}</id>
        </domains>
        <publish>
          <topics>
{pubs}          </topics>
        </publish>
        <subscribe>
          <topics>
{subs}          </topics>
        </subscribe>
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
"#,
        pubs = topics(&grant.publish),
        subs = topics(&grant.subscribe),
    )
}

/// `YYYY-MM-DDTHH:MM:SS` (UTC) of a Unix time, the form DDS permissions use.
fn xml_datetime(unix_s: u64) -> String {
    let t = crate::utc::UtcDateTime::from_unix_s(unix_s as i64);
    format!(
        "{:04}-{:02}-{:02}T{:02}:{:02}:{:02}",
        t.year, t.month, t.day, t.hour, t.minute, t.second
    )
}

fn new_key() -> Result<PKey<Private>, KeystoreError> {
    let group = EcGroup::from_curve_name(Nid::X9_62_PRIME256V1).map_err(crypto("P-256 curve"))?;
    let ec = EcKey::generate(&group).map_err(crypto("generating a P-256 key"))?;
    PKey::from_ec_key(ec).map_err(crypto("generating a P-256 key"))
}

fn build_cert(
    subject: &openssl::x509::X509NameRef,
    issuer: &openssl::x509::X509NameRef,
    key: &PKey<Private>,
    signer: &PKey<Private>,
    ca: bool,
) -> Result<X509, KeystoreError> {
    let what = "building a certificate";
    let mut b = X509Builder::new().map_err(crypto(what))?;
    b.set_version(2).map_err(crypto(what))?;
    let mut serial = BigNum::new().map_err(crypto(what))?;
    serial
        .rand(159, MsbOption::MAYBE_ZERO, false)
        .map_err(crypto(what))?;
    let serial = serial.to_asn1_integer().map_err(crypto(what))?;
    b.set_serial_number(&serial).map_err(crypto(what))?;
    b.set_subject_name(subject).map_err(crypto(what))?;
    b.set_issuer_name(issuer).map_err(crypto(what))?;
    b.set_pubkey(key).map_err(crypto(what))?;
    let not_before = Asn1Time::days_from_now(0).map_err(crypto(what))?;
    b.set_not_before(&not_before).map_err(crypto(what))?;
    let not_after = Asn1Time::days_from_now(VALIDITY_DAYS).map_err(crypto(what))?;
    b.set_not_after(&not_after).map_err(crypto(what))?;
    let constraints = if ca {
        BasicConstraints::new().critical().ca().pathlen(1).build()
    } else {
        BasicConstraints::new().build()
    };
    b.append_extension(constraints.map_err(crypto(what))?)
        .map_err(crypto(what))?;
    b.sign(signer, MessageDigest::sha256())
        .map_err(crypto("signing a certificate"))?;
    Ok(b.build())
}

/// S/MIME, detached signature over text/plain content: what sros2 writes.
fn smime_sign(cert: &X509, key: &PKey<Private>, data: &[u8]) -> Result<Vec<u8>, KeystoreError> {
    let flags = Pkcs7Flags::DETACHED | Pkcs7Flags::TEXT;
    let certs = Stack::new().map_err(crypto("S/MIME signing"))?;
    let p7 = Pkcs7::sign(cert, key, &certs, data, flags).map_err(crypto("S/MIME signing"))?;
    p7.to_smime(data, flags).map_err(crypto("S/MIME signing"))
}

fn key_pem(key: &PKey<Private>) -> Result<Vec<u8>, KeystoreError> {
    key.private_key_to_pem_pkcs8()
        .map_err(crypto("writing a key"))
}

fn cert_pem(cert: &X509) -> Result<Vec<u8>, KeystoreError> {
    cert.to_pem().map_err(crypto("writing a certificate"))
}

fn read_cert(path: &Path) -> Result<X509, KeystoreError> {
    let pem = fs::read(path).map_err(io(path))?;
    X509::from_pem(&pem).map_err(|source| KeystoreError::Crypto {
        what: format!("reading the certificate {}", path.display()),
        source,
    })
}

fn read_key(path: &Path) -> Result<PKey<Private>, KeystoreError> {
    let pem = fs::read(path).map_err(io(path))?;
    PKey::private_key_from_pem(&pem).map_err(|source| KeystoreError::Crypto {
        what: format!("reading the key {}", path.display()),
        source,
    })
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), KeystoreError> {
    fs::write(path, bytes).map_err(io(path))
}

/// A private key, readable by its owner only.
fn write_private(path: &Path, bytes: &[u8]) -> Result<(), KeystoreError> {
    use std::{io::Write as _, os::unix::fs::OpenOptionsExt as _};
    let mut f = fs::OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(true)
        .mode(0o600)
        .open(path)
        .map_err(io(path))?;
    f.write_all(bytes).map_err(io(path))
}

/// A relative symbolic link `dst` -> `target`, replacing what was there (as sros2 does).
fn symlink(target: &Path, dst: &Path) -> Result<(), KeystoreError> {
    if dst.symlink_metadata().is_ok() {
        fs::remove_file(dst).map_err(io(dst))?;
    }
    std::os::unix::fs::symlink(target, dst).map_err(io(dst))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn xml_datetime_matches_known_dates() {
        assert_eq!(xml_datetime(0), "1970-01-01T00:00:00");
        // 2024-02-29T12:34:56Z, a leap day.
        assert_eq!(xml_datetime(1_709_210_096), "2024-02-29T12:34:56");
        assert_eq!(xml_datetime(4_102_444_800), "2100-01-01T00:00:00");
    }

    #[test]
    fn enclave_paths_are_checked_like_ros_namespaces() {
        for ok in ["/", "/quarter_car", "/car1/quarter_car", "/_x"] {
            assert!(check_enclave_path(ok).is_ok(), "{ok}");
        }
        for bad in ["", "quarter_car", "/1car", "/a//b", "/a/", "/a-b", "/a b"] {
            assert!(check_enclave_path(bad).is_err(), "{bad}");
        }
    }
}
