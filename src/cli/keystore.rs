//! `quarter-car keystore`: make an SROS2 keystore and its enclaves (the layout `ros2 security
//! create_keystore` and `create_enclave` write) without installing sros2 or calling `openssl`.
//!
//! ```sh
//! quarter-car keystore create ks
//! quarter-car keystore enclave ks /quarter_car                     # the node
//! quarter-car keystore enclave ks /viewer --reads-state-of /quarter_car
//! quarter-car keystore enclave ks /driver --drives /quarter_car
//! ROS_SECURITY_KEYSTORE=ks ROS_SECURITY_ENABLE=true ROS_SECURITY_STRATEGY=Enforce quarter-car run
//! ```

use std::path::PathBuf;

use anyhow::Context as _;
use quarter_car::keystore::{self, Role};

/// `quarter-car keystore`.
#[derive(Debug, Clone, clap::Args)]
pub struct KeystoreArgs {
    /// What to make.
    #[command(subcommand)]
    pub what: KeystoreCommand,
}

/// The keystore subcommands.
#[derive(Debug, Clone, clap::Subcommand)]
pub enum KeystoreCommand {
    /// Make a keystore in DIR: one CA for identities and permissions, and sros2's default
    /// governance (authenticated participants only, discovery and every topic's data encrypted)
    /// signed by it.
    Create {
        /// The keystore directory (created if missing; refused if it already holds a keystore).
        dir: PathBuf,
        /// The ROS domain the governance and permissions are for [default: ROS_DOMAIN_ID, else 0].
        #[arg(long, value_name = "ID", value_parser = clap::value_parser!(u16).range(0..=232))]
        domain: Option<u16>,
    },
    /// Make enclave ENCLAVE in keystore DIR: its key, its certificate (CN=ENCLAVE) and its
    /// signed permissions. Without --reads-state-of it is the node's enclave (ENCLAVE is the
    /// node's fully qualified name) and may use exactly the node's topics and services.
    Enclave {
        /// The keystore directory (made by `keystore create`).
        dir: PathBuf,
        /// The enclave path, absolute (`/quarter_car`, `/car1/quarter_car`).
        enclave: String,
        /// Make a peer's enclave instead that may only read the state of this node (its fully
        /// qualified name, `/quarter_car`).
        #[arg(long, value_name = "NODE", conflicts_with = "drives")]
        reads_state_of: Option<String>,
        /// Make a peer's enclave instead that drives this node (its fully qualified name): reads
        /// its state, publishes its road and calls its parameter services, nothing else of it.
        #[arg(long, value_name = "NODE")]
        drives: Option<String>,
        /// The ROS domain the permissions are for [default: ROS_DOMAIN_ID, else 0].
        #[arg(long, value_name = "ID", value_parser = clap::value_parser!(u16).range(0..=232))]
        domain: Option<u16>,
    },
}

/// Runs `quarter-car keystore ...`.
pub fn run(args: &KeystoreArgs) -> anyhow::Result<()> {
    match &args.what {
        KeystoreCommand::Create { dir, domain } => {
            let domain = domain_or_env(*domain)?;
            keystore::create(dir, domain).context("keystore create")?;
            println!(
                "keystore {} for domain {domain}: CA public/ca.cert.pem, governance \
                 enclaves/governance.p7s",
                dir.display()
            );
        }
        KeystoreCommand::Enclave {
            dir,
            enclave,
            reads_state_of,
            drives,
            domain,
        } => {
            let role = match (reads_state_of, drives) {
                (Some(node), _) => Role::StateReader { node: node.clone() },
                (None, Some(node)) => Role::Driver { node: node.clone() },
                (None, None) => Role::Node,
            };
            let domain = domain_or_env(*domain)?;
            let made = keystore::create_enclave(dir, enclave, &role, domain)
                .context("keystore enclave")?;
            let what = match &role {
                Role::Node => format!("the node {enclave}'s topics and services"),
                Role::StateReader { node } => format!("reading {node}/state"),
                Role::Driver { node } => format!(
                    "reading {node}/state, publishing {node}/road_profile and calling {node}'s \
                     parameter services"
                ),
            };
            println!(
                "enclave {enclave} in {}: permissions for {what}",
                made.display()
            );
        }
    }
    Ok(())
}

/// `--domain`, else `ROS_DOMAIN_ID` (as sros2 takes it), else 0.
fn domain_or_env(domain: Option<u16>) -> anyhow::Result<u16> {
    if let Some(d) = domain {
        return Ok(d);
    }
    match std::env::var("ROS_DOMAIN_ID") {
        Ok(s) if !s.trim().is_empty() => match s.trim().parse::<u16>() {
            Ok(d) if d <= 232 => Ok(d),
            _ => anyhow::bail!("ROS_DOMAIN_ID={s:?} is not a domain number (0-232)"),
        },
        _ => Ok(0),
    }
}
