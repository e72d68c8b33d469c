//! The fleet's certificates, made with rcgen: one CA, the trainer's certificate (a TLS server for
//! the robots, and a client for the operator's tools) and one client certificate per robot. Each
//! certificate's common name is its holder's identity: Zenoh's access control matches it.

use rcgen::{
    BasicConstraints, CertificateParams, DistinguishedName, DnType, ExtendedKeyUsagePurpose, IsCa, Issuer,
    KeyPair, KeyUsagePurpose,
};
use time::{Duration, OffsetDateTime};

/// The common name of the trainer's certificate.
pub const TRAINER_CN: &str = "trainer";

/// How long certificates stay valid: long enough for a field season, short enough that a lost robot's
/// credentials die on their own.
const VALIDITY_DAYS: i64 = 400;

#[derive(Debug, thiserror::Error)]
#[error("making certificates: {0}")]
pub struct PkiError(#[from] rcgen::Error);

/// A certificate and its private key, PEM.
pub struct Credential {
    pub cert_pem: String,
    pub key_pem: String,
}

pub struct FleetCa {
    params: CertificateParams,
    key: KeyPair,
    pub cert_pem: String,
}

fn validity(params: &mut CertificateParams) {
    let now = OffsetDateTime::now_utc();
    params.not_before = now - Duration::hours(1);
    params.not_after = now + Duration::days(VALIDITY_DAYS);
}

fn named(cn: &str) -> DistinguishedName {
    let mut dn = DistinguishedName::new();
    dn.push(DnType::CommonName, cn);
    dn.push(DnType::OrganizationName, "TerraPN fleet");
    dn
}

impl FleetCa {
    /// The CA's parameters: its name is derived from the fleet's, so that a CA loaded back from its
    /// key and certificate issues certificates whose issuer matches the first ones exactly.
    fn params(fleet: &str) -> CertificateParams {
        let mut params = CertificateParams::default();
        params.distinguished_name = named(&format!("TerraPN fleet CA ({fleet})"));
        params.is_ca = IsCa::Ca(BasicConstraints::Constrained(0));
        params.key_usages = vec![KeyUsagePurpose::KeyCertSign, KeyUsagePurpose::CrlSign];
        params
    }

    /// A fresh CA for `fleet`.
    pub fn generate(fleet: &str) -> Result<Self, PkiError> {
        let mut params = Self::params(fleet);
        validity(&mut params);
        let key = KeyPair::generate()?;
        let cert = params.self_signed(&key)?;
        Ok(Self {
            cert_pem: cert.pem(),
            params,
            key,
        })
    }

    /// The CA of `fleet` from its certificate and private key (PEM), to issue more certificates.
    pub fn load(fleet: &str, cert_pem: String, key_pem: &str) -> Result<Self, PkiError> {
        Ok(Self {
            params: Self::params(fleet),
            key: KeyPair::from_pem(key_pem)?,
            cert_pem,
        })
    }

    /// The CA's private key (PEM): whoever holds it can mint any identity of the fleet.
    pub fn key_pem(&self) -> String {
        self.key.serialize_pem()
    }

    /// A certificate for `cn`, signed by the CA. `hosts` (DNS names or IP addresses) make it a TLS
    /// server certificate too.
    pub fn issue(&self, cn: &str, hosts: &[String]) -> Result<Credential, PkiError> {
        let mut params = CertificateParams::new(hosts.to_vec())?;
        params.distinguished_name = named(cn);
        params.key_usages = vec![
            KeyUsagePurpose::DigitalSignature,
            KeyUsagePurpose::KeyEncipherment,
        ];
        params.extended_key_usages = vec![ExtendedKeyUsagePurpose::ClientAuth];
        if !hosts.is_empty() {
            params
                .extended_key_usages
                .push(ExtendedKeyUsagePurpose::ServerAuth);
        }
        validity(&mut params);
        let key = KeyPair::generate()?;
        let issuer = Issuer::from_params(&self.params, &self.key);
        let cert = params.signed_by(&key, &issuer)?;
        Ok(Credential {
            cert_pem: cert.pem(),
            key_pem: key.serialize_pem(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Checked with an independent parser (x509-parser, which rustls' ecosystem uses): the chain,
    /// the names and the usages a TLS stack will look at.
    #[test]
    fn issued_certificates_carry_their_names_and_usages() {
        let ca = FleetCa::generate("test").expect("ca");
        let robot = ca.issue("husky1", &[]).expect("robot");
        let trainer = ca
            .issue(TRAINER_CN, &["localhost".into(), "127.0.0.1".into()])
            .expect("trainer");
        let parse = |pem: &str| {
            let (_, p) = x509_parser::pem::parse_x509_pem(pem.as_bytes()).expect("pem");
            p
        };
        let (ca_pem, robot_pem, trainer_pem) = (
            parse(&ca.cert_pem),
            parse(&robot.cert_pem),
            parse(&trainer.cert_pem),
        );
        let ca_cert = ca_pem.parse_x509().expect("ca der");
        let robot_cert = robot_pem.parse_x509().expect("robot der");
        let trainer_cert = trainer_pem.parse_x509().expect("trainer der");
        assert!(ca_cert.is_ca());
        let cn = |c: &x509_parser::certificate::X509Certificate| {
            c.subject()
                .iter_common_name()
                .next()
                .and_then(|n| n.as_str().ok())
                .map(str::to_string)
        };
        assert_eq!(cn(&robot_cert).as_deref(), Some("husky1"));
        assert_eq!(cn(&trainer_cert).as_deref(), Some("trainer"));
        assert_eq!(robot_cert.issuer(), ca_cert.subject());
        robot_cert
            .verify_signature(Some(ca_cert.public_key()))
            .expect("signed by the CA");
        let eku = |c: &x509_parser::certificate::X509Certificate| {
            let e = c.extended_key_usage().expect("eku").expect("present").value;
            (e.client_auth, e.server_auth)
        };
        assert_eq!(eku(&robot_cert), (true, false), "a robot is a client only");
        assert_eq!(eku(&trainer_cert), (true, true));
        let sans = trainer_cert
            .subject_alternative_name()
            .expect("san")
            .expect("present")
            .value
            .general_names
            .len();
        assert_eq!(sans, 2);
        assert!(robot.key_pem.contains("PRIVATE KEY"));

        // The same CA loaded back from its files issues certificates that chain to it just alike.
        let again = FleetCa::load("test", ca.cert_pem.clone(), &ca.key_pem()).expect("load");
        let later = again.issue("husky2", &[]).expect("later robot");
        let later_pem = parse(&later.cert_pem);
        let later_cert = later_pem.parse_x509().expect("later der");
        assert_eq!(later_cert.issuer(), ca_cert.subject());
        later_cert
            .verify_signature(Some(ca_cert.public_key()))
            .expect("signed by the first CA");
        let other = FleetCa::generate("test").expect("another CA of the same name");
        let stranger_pem = parse(&other.issue("husky3", &[]).expect("stranger").cert_pem);
        let stranger = stranger_pem.parse_x509().expect("stranger der");
        assert!(
            stranger.verify_signature(Some(ca_cert.public_key())).is_err(),
            "a CA with the same name but another key must not pass"
        );
    }
}
