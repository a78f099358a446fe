//! SROS2 (DDS Security) the way rcl sets it up, on RustDDS's built-in plugins.
//!
//! The environment, with rcl's semantics (`rcl/src/rcl/security.c`, Jazzy):
//! - `ROS_SECURITY_ENABLE`: security is on only when it is exactly `true`.
//! - `ROS_SECURITY_STRATEGY`: `Enforce` (exactly) refuses to start without valid files; anything
//!   else is permissive: a node whose enclave or files are missing starts unsecured, with a warning.
//! - `ROS_SECURITY_KEYSTORE`: the keystore (`ros2 security create_keystore`); the node's files are
//!   in `KEYSTORE/enclaves/ENCLAVE/`.
//! - The enclave: `ROS_SECURITY_ENCLAVE_OVERRIDE` if set and not empty, else `--ros-args --enclave E`
//!   (`-e E`), else `/`.
//!
//! The files are the ROS default names ([`FILES`]). Before the participant is created,
//! [`check_enclave`] reads and checks each of them (a missing file, a certificate not issued by
//! the identity CA or outside its validity period, a key that does not belong to the certificate,
//! a governance or permissions document whose S/MIME signature does not verify against the
//! permissions CA), so that the node stops with a message naming the file and the reason.
//! RustDDS 0.15.1 checks most of these too, but its messages do not always name the file, and it
//! does not check certificate validity periods at all (see docs/SECURITY.md).
//!
//! An invalid file is an error under both strategies, as in rcl (the middleware cannot create a
//! secured participant from it); only *missing* files fall back to unsecured under Permissive.

use std::path::{Path, PathBuf};

use openssl::{
    nid::Nid,
    pkcs7::{Pkcs7, Pkcs7Flags},
    pkey::{PKey, Private},
    stack::Stack,
    x509::{store::X509StoreBuilder, X509},
};

/// `true` turns security on.
pub const ROS_SECURITY_ENABLE: &str = "ROS_SECURITY_ENABLE";
/// `Enforce` or (anything else) permissive.
pub const ROS_SECURITY_STRATEGY: &str = "ROS_SECURITY_STRATEGY";
/// The keystore directory.
pub const ROS_SECURITY_KEYSTORE: &str = "ROS_SECURITY_KEYSTORE";
/// Overrides the enclave of every node of the process.
pub const ROS_SECURITY_ENCLAVE_OVERRIDE: &str = "ROS_SECURITY_ENCLAVE_OVERRIDE";

/// The identity CA's certificate.
pub const IDENTITY_CA: &str = "identity_ca.cert.pem";
/// The participant's identity certificate.
pub const CERT: &str = "cert.pem";
/// The participant's private key (unencrypted PEM, as sros2 writes it).
pub const KEY: &str = "key.pem";
/// The permissions CA's certificate.
pub const PERMISSIONS_CA: &str = "permissions_ca.cert.pem";
/// The signed domain governance document.
pub const GOVERNANCE: &str = "governance.p7s";
/// The signed participant permissions document.
pub const PERMISSIONS: &str = "permissions.p7s";
/// The files a secured participant reads, in the order they are checked (rmw_dds_common's names).
pub const FILES: [&str; 6] = [
    IDENTITY_CA,
    CERT,
    KEY,
    PERMISSIONS_CA,
    GOVERNANCE,
    PERMISSIONS,
];

/// How a node reacts to missing security files.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Strategy {
    /// Refuse to start.
    Enforce,
    /// Start unsecured, with a warning.
    Permissive,
}

/// The security variables of the environment.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct SecurityEnv {
    /// `ROS_SECURITY_ENABLE` is exactly `true`.
    pub enable: bool,
    /// `ROS_SECURITY_STRATEGY` is exactly `Enforce`.
    pub enforce: bool,
    /// `ROS_SECURITY_KEYSTORE`, if set and not empty.
    pub keystore: Option<PathBuf>,
    /// `ROS_SECURITY_ENCLAVE_OVERRIDE`, if set and not empty.
    pub enclave_override: Option<String>,
}

impl SecurityEnv {
    /// Reads the process environment.
    pub fn from_env() -> Self {
        Self::from_lookup(|k| std::env::var(k).ok())
    }

    /// Reads the variables through `get` (tests, `fjr launch`).
    pub fn from_lookup(get: impl Fn(&str) -> Option<String>) -> Self {
        let non_empty = |k: &str| get(k).filter(|v| !v.is_empty());
        Self {
            enable: get(ROS_SECURITY_ENABLE).as_deref() == Some("true"),
            enforce: get(ROS_SECURITY_STRATEGY).as_deref() == Some("Enforce"),
            keystore: non_empty(ROS_SECURITY_KEYSTORE).map(PathBuf::from),
            enclave_override: non_empty(ROS_SECURITY_ENCLAVE_OVERRIDE),
        }
    }

    /// The strategy.
    pub fn strategy(&self) -> Strategy {
        if self.enforce {
            Strategy::Enforce
        } else {
            Strategy::Permissive
        }
    }

    /// The enclave of a node given `--enclave` value `arg`: the override, else `arg`, else `/`.
    pub fn enclave(&self, arg: Option<&str>) -> String {
        self.enclave_override
            .clone()
            .or_else(|| arg.filter(|a| !a.is_empty()).map(str::to_owned))
            .unwrap_or_else(|| "/".to_owned())
    }

    /// What a node with `--enclave` value `enclave_arg` does: see [`Security`]. Checks the files
    /// (see [`check_enclave`]) for `domain_id`.
    pub fn resolve(
        &self,
        enclave_arg: Option<&str>,
        domain_id: u16,
    ) -> Result<Security, SecurityError> {
        if !self.enable {
            return Ok(Security::Off);
        }
        let enclave = self.enclave(enclave_arg);
        validate_enclave_name(&enclave)?;
        let missing = |e: SecurityError| -> Result<Security, SecurityError> {
            match self.strategy() {
                Strategy::Enforce => Err(e),
                Strategy::Permissive => Ok(Security::Unsecured {
                    warning: format!(
                        "{e}; {ROS_SECURITY_STRATEGY} is not Enforce: running WITHOUT security"
                    ),
                }),
            }
        };
        let Some(keystore) = &self.keystore else {
            return missing(SecurityError::NoKeystore);
        };
        let dir = keystore
            .join("enclaves")
            .join(enclave.trim_start_matches('/'));
        if !dir.is_dir() {
            return missing(SecurityError::NoEnclave {
                enclave,
                dir,
                keystore: keystore.clone(),
            });
        }
        if let Some(f) = FILES.iter().map(|f| dir.join(f)).find(|p| !p.is_file()) {
            return missing(SecurityError::MissingFile { path: f });
        }
        check_enclave(&dir, domain_id)?;
        Ok(Security::On { enclave, dir })
    }
}

/// What a node does about security.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Security {
    /// `ROS_SECURITY_ENABLE` is not `true`: a plain participant, as without this module.
    Off,
    /// A secured participant from the files in `dir`, checked.
    On {
        /// The enclave's name (`/fjr/fjr_plant_node`).
        enclave: String,
        /// `KEYSTORE/enclaves/ENCLAVE`.
        dir: PathBuf,
    },
    /// Permissive and something missing: a plain participant, and this warning to log.
    Unsecured {
        /// What is missing.
        warning: String,
    },
}

/// Why a node cannot have the security it was asked for.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SecurityError {
    /// `ROS_SECURITY_ENABLE=true` without a keystore.
    #[error("{ROS_SECURITY_ENABLE}=true but {ROS_SECURITY_KEYSTORE} is not set")]
    NoKeystore,
    /// The enclave is not an absolute ROS namespace-like path.
    #[error("enclave '{enclave}' is invalid: {reason}")]
    BadEnclave {
        /// The name.
        enclave: String,
        /// The rule it breaks.
        reason: String,
    },
    /// The keystore has no directory for the enclave.
    #[error("enclave '{enclave}': no such directory {} in the keystore {} (create it with `ros2 security create_enclave {} {enclave}`)", dir.display(), keystore.display(), keystore.display())]
    NoEnclave {
        /// The enclave's name.
        enclave: String,
        /// Where its files would be.
        dir: PathBuf,
        /// `ROS_SECURITY_KEYSTORE`.
        keystore: PathBuf,
    },
    /// A security file does not exist.
    #[error("{}: no such file", path.display())]
    MissingFile {
        /// The file.
        path: PathBuf,
    },
    /// A security file exists but is not valid.
    #[error("{}: {reason}", path.display())]
    InvalidFile {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
}

/// rcl's rule for enclave names: an absolute path of ROS name tokens, `/` for the root.
pub fn validate_enclave_name(enclave: &str) -> Result<(), SecurityError> {
    let bad = |reason: &str| SecurityError::BadEnclave {
        enclave: enclave.to_owned(),
        reason: reason.to_owned(),
    };
    if !enclave.starts_with('/') {
        return Err(bad("it must start with '/'"));
    }
    if enclave == "/" {
        return Ok(());
    }
    for token in enclave[1..].split('/') {
        if token.is_empty() {
            return Err(bad("it has an empty path element ('//' or a trailing '/')"));
        }
        if token.starts_with(|c: char| c.is_ascii_digit()) {
            return Err(bad("a path element must not start with a digit"));
        }
        if !token.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(bad(
                "path elements may contain only letters, digits and '_'",
            ));
        }
    }
    Ok(())
}

fn read(path: &Path) -> Result<Vec<u8>, SecurityError> {
    std::fs::read(path).map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            SecurityError::MissingFile {
                path: path.to_owned(),
            }
        } else {
            SecurityError::InvalidFile {
                path: path.to_owned(),
                reason: format!("cannot read it: {e}"),
            }
        }
    })
}

fn invalid(path: &Path, reason: impl Into<String>) -> SecurityError {
    SecurityError::InvalidFile {
        path: path.to_owned(),
        reason: reason.into(),
    }
}

fn common_name(name: &openssl::x509::X509NameRef) -> String {
    name.entries_by_nid(Nid::COMMONNAME)
        .next()
        .and_then(|e| e.data().to_string().ok())
        .map(|s| format!("CN={s}"))
        .unwrap_or_else(|| "(no CN)".to_owned())
}

fn subject(cert: &X509) -> String {
    common_name(cert.subject_name())
}

fn issuer(cert: &X509) -> String {
    common_name(cert.issuer_name())
}

fn certificate(path: &Path) -> Result<X509, SecurityError> {
    let pem = read(path)?;
    let cert = X509::from_pem(&pem)
        .map_err(|e| invalid(path, format!("not a PEM X.509 certificate ({e})")))?;
    let now = openssl::asn1::Asn1Time::days_from_now(0)
        .map_err(|e| invalid(path, format!("cannot get the current time ({e})")))?;
    if cert.not_before() > now {
        return Err(invalid(
            path,
            format!(
                "certificate {} is not valid yet (valid from {})",
                subject(&cert),
                cert.not_before()
            ),
        ));
    }
    if cert.not_after() < now {
        return Err(invalid(
            path,
            format!(
                "certificate {} expired on {}",
                subject(&cert),
                cert.not_after()
            ),
        ));
    }
    Ok(cert)
}

fn private_key(path: &Path) -> Result<PKey<Private>, SecurityError> {
    let pem = read(path)?;
    PKey::private_key_from_pem(&pem).map_err(|e| {
        invalid(
            path,
            format!("not an unencrypted PEM private key ({e}); RustDDS 0.15.1 cannot decrypt keys"),
        )
    })
}

/// Verifies the S/MIME signature of `path` against the permissions CA; returns the signed XML.
fn signed_document(path: &Path, ca: &X509, ca_path: &Path) -> Result<Vec<u8>, SecurityError> {
    let smime = read(path)?;
    let (pkcs7, content) = Pkcs7::from_smime(&smime)
        .map_err(|e| invalid(path, format!("not an S/MIME signed document ({e})")))?;
    let mut store = X509StoreBuilder::new().map_err(|e| invalid(path, e.to_string()))?;
    store
        .add_cert(ca.clone())
        .map_err(|e| invalid(path, e.to_string()))?;
    let store = store.build();
    let certs = Stack::new().map_err(|e| invalid(path, e.to_string()))?;
    let mut out = Vec::new();
    pkcs7
        .verify(
            &certs,
            &store,
            content.as_deref(),
            Some(&mut out),
            Pkcs7Flags::empty(),
        )
        .map_err(|e| {
            invalid(
                path,
                format!(
                    "its signature does not verify against the permissions CA {} in {} \
                     (the document was changed after signing, or signed by another CA): {e}",
                    subject(ca),
                    ca_path.display()
                ),
            )
        })?;
    Ok(out)
}

/// Checks the six files of the enclave directory `dir` for a participant in `domain_id`, and
/// names the first bad file and why: every file readable; the certificates PEM X.509 inside their
/// validity period; `cert.pem` issued by the identity CA; `key.pem` the key of `cert.pem`;
/// governance and permissions signed by the permissions CA; the governance with a rule for
/// `domain_id`; the permissions with a grant for `cert.pem`'s subject.
pub fn check_enclave(dir: &Path, domain_id: u16) -> Result<(), SecurityError> {
    let p = |f: &str| dir.join(f);
    let identity_ca = certificate(&p(IDENTITY_CA))?;
    let cert = certificate(&p(CERT))?;
    let ca_key = identity_ca
        .public_key()
        .map_err(|e| invalid(&p(IDENTITY_CA), format!("no public key ({e})")))?;
    if !cert.verify(&ca_key).unwrap_or(false) {
        return Err(invalid(
            &p(CERT),
            format!(
                "certificate {} (issuer {}) is not signed by the identity CA {} in {}",
                subject(&cert),
                issuer(&cert),
                subject(&identity_ca),
                p(IDENTITY_CA).display()
            ),
        ));
    }
    let key = private_key(&p(KEY))?;
    let cert_key = cert
        .public_key()
        .map_err(|e| invalid(&p(CERT), format!("no public key ({e})")))?;
    if !key.public_eq(&cert_key) {
        return Err(invalid(
            &p(KEY),
            format!(
                "this private key does not belong to the certificate {} in {}",
                subject(&cert),
                p(CERT).display()
            ),
        ));
    }
    let permissions_ca = certificate(&p(PERMISSIONS_CA))?;
    let governance = signed_document(&p(GOVERNANCE), &permissions_ca, &p(PERMISSIONS_CA))?;
    let governance = String::from_utf8_lossy(&governance);
    if !document_names_domain(&governance, domain_id) {
        return Err(invalid(
            &p(GOVERNANCE),
            format!(
                "no domain rule for domain {domain_id} (ROS_DOMAIN_ID); sros2 writes the domain \
                 id of ROS_DOMAIN_ID at create_keystore time"
            ),
        ));
    }
    let permissions = signed_document(&p(PERMISSIONS), &permissions_ca, &p(PERMISSIONS_CA))?;
    let permissions = String::from_utf8_lossy(&permissions);
    let cn = subject(&cert);
    if !permissions.contains(&format!("<subject_name>{cn}</subject_name>")) {
        return Err(invalid(
            &p(PERMISSIONS),
            format!("no grant for the subject {cn} of {}", p(CERT).display()),
        ));
    }
    if !document_names_domain(&permissions, domain_id) {
        return Err(invalid(
            &p(PERMISSIONS),
            format!("no rule for domain {domain_id} (ROS_DOMAIN_ID)"),
        ));
    }
    Ok(())
}

/// Whether an sros2 governance or permissions document names `domain_id`: an `<id>` equal to it
/// or an `<id_range>` that holds it. A textual scan of the (already signature-checked) XML; RustDDS
/// parses the documents properly when it creates the participant.
fn document_names_domain(xml: &str, domain_id: u16) -> bool {
    let ids = xml
        .split("<id>")
        .skip(1)
        .filter_map(|s| s.split("</id>").next())
        .any(|v| v.trim().parse::<u16>() == Ok(domain_id));
    let ranges = xml.split("<id_range>").skip(1).any(|r| {
        let tag = |t: &str| {
            r.split(&format!("<{t}>"))
                .nth(1)
                .and_then(|s| s.split(&format!("</{t}>")).next())
                .and_then(|v| v.trim().parse::<u16>().ok())
        };
        let min = tag("min").unwrap_or(0);
        let max = tag("max").unwrap_or(u16::MAX);
        (min..=max).contains(&domain_id)
    });
    ids || ranges
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    fn env(vars: &[(&str, &str)]) -> SecurityEnv {
        let m: HashMap<String, String> = vars
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        SecurityEnv::from_lookup(|k| m.get(k).cloned())
    }

    #[test]
    fn rcl_semantics_of_the_variables() {
        assert!(!env(&[]).enable);
        assert!(
            !env(&[(ROS_SECURITY_ENABLE, "True")]).enable,
            "exactly 'true'"
        );
        assert!(env(&[(ROS_SECURITY_ENABLE, "true")]).enable);
        assert_eq!(env(&[]).strategy(), Strategy::Permissive);
        assert_eq!(
            env(&[(ROS_SECURITY_STRATEGY, "enforce")]).strategy(),
            Strategy::Permissive,
            "exactly 'Enforce'"
        );
        assert_eq!(
            env(&[(ROS_SECURITY_STRATEGY, "Enforce")]).strategy(),
            Strategy::Enforce
        );
        assert_eq!(env(&[]).enclave(None), "/");
        assert_eq!(env(&[]).enclave(Some("/fjr/a")), "/fjr/a");
        assert_eq!(
            env(&[(ROS_SECURITY_ENCLAVE_OVERRIDE, "/o")]).enclave(Some("/fjr/a")),
            "/o"
        );
        assert_eq!(
            env(&[(ROS_SECURITY_ENCLAVE_OVERRIDE, "")]).enclave(Some("/fjr/a")),
            "/fjr/a"
        );
        assert_eq!(env(&[(ROS_SECURITY_KEYSTORE, "")]).keystore, None);
    }

    #[test]
    fn off_unless_enabled() {
        let e = env(&[(ROS_SECURITY_STRATEGY, "Enforce")]);
        assert_eq!(e.resolve(Some("/nope"), 0), Ok(Security::Off));
    }

    #[test]
    fn missing_keystore_or_enclave_enforce_vs_permissive() {
        let ks = std::env::temp_dir().join(format!("fjr-sec-unit-{}", std::process::id()));
        std::fs::create_dir_all(ks.join("enclaves/fjr/half")).unwrap();
        let ks_s = ks.to_str().unwrap();
        let enforce = env(&[
            (ROS_SECURITY_ENABLE, "true"),
            (ROS_SECURITY_STRATEGY, "Enforce"),
            (ROS_SECURITY_KEYSTORE, ks_s),
        ]);
        let e = enforce.resolve(Some("/fjr/none"), 0).unwrap_err();
        assert!(matches!(e, SecurityError::NoEnclave { .. }), "{e}");
        assert!(
            e.to_string().contains("/fjr/none") && e.to_string().contains(ks_s),
            "{e}"
        );
        let e = enforce.resolve(Some("/fjr/half"), 0).unwrap_err();
        assert_eq!(
            e,
            SecurityError::MissingFile {
                path: ks.join("enclaves/fjr/half").join(IDENTITY_CA)
            }
        );
        let e = enforce.resolve(Some("fjr/rel"), 0).unwrap_err();
        assert!(matches!(e, SecurityError::BadEnclave { .. }), "{e}");

        let permissive = env(&[(ROS_SECURITY_ENABLE, "true"), (ROS_SECURITY_KEYSTORE, ks_s)]);
        match permissive.resolve(Some("/fjr/none"), 0).unwrap() {
            Security::Unsecured { warning } => {
                assert!(
                    warning.contains("/fjr/none") && warning.contains("WITHOUT"),
                    "{warning}"
                )
            }
            s => panic!("{s:?}"),
        }
        let no_keystore = env(&[
            (ROS_SECURITY_ENABLE, "true"),
            (ROS_SECURITY_STRATEGY, "Enforce"),
        ]);
        assert_eq!(no_keystore.resolve(None, 0), Err(SecurityError::NoKeystore));
        std::fs::remove_dir_all(&ks).unwrap();
    }

    #[test]
    fn enclave_names() {
        for ok in ["/", "/fjr", "/fjr/fjr_plant_node", "/a1/_b"] {
            validate_enclave_name(ok).unwrap();
        }
        for bad in ["", "fjr", "/fjr/", "//a", "/1a", "/a-b", "/a b"] {
            assert!(validate_enclave_name(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn domain_ids_in_documents() {
        let x = "<domains><id>7</id></domains>";
        assert!(document_names_domain(x, 7));
        assert!(!document_names_domain(x, 70));
        let r = "<domains><id_range><min>3</min><max>9</max></id_range></domains>";
        assert!(document_names_domain(r, 3) && document_names_domain(r, 9));
        assert!(!document_names_domain(r, 10));
    }
}
