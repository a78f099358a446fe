//! SROS2 with keystores made by the real sros2 0.13.0 from config/security/fjr.policy.xml: two
//! secured participants exchange a topic; the node context refuses to start under Enforce, naming
//! the file and the reason, for a certificate from another CA, an expired certificate, a tampered
//! permissions file and a missing enclave; Permissive starts unsecured.
//!
//! Each test in its own loopback-only namespace and domain (the keystore is made for that domain).

mod common;
#[path = "sros2/mod.rs"]
mod sros2;

use std::time::{Duration, Instant};

use common::*;
use fjr_msgs::JointState;
use fjr_ros::{
    context::{create_node_context_with, state_qos, ContextError},
    names::NodeIdentity,
    ros_args::RosArgs,
    security::{Security, SecurityEnv, SecurityError},
    topics,
};
use ros2_client::NodeOptions;

const PLANT: &str = "/fjr/fjr_plant_node";
const CONTROLLER: &str = "/fjr/fjr_controller_node";

fn env(ks: &std::path::Path, enforce: bool) -> SecurityEnv {
    SecurityEnv {
        enable: true,
        enforce,
        keystore: Some(ks.to_owned()),
        enclave_override: None,
    }
}

fn refusal(env: &SecurityEnv, domain: u16, enclave: &str) -> SecurityError {
    match create_node_context_with(env, Some(domain), Some(enclave), "test") {
        Err(ContextError::Security(e)) => e,
        Err(e) => panic!("not refused by the checks but by: {e}"),
        Ok(_) => panic!("started"),
    }
}

#[test]
fn secured_pair_exchanges_a_topic() {
    let Some(iso) = fjr_ros::isolated!() else {
        return;
    };
    let ks = sros2::keystore(&sros2::scratch("pair"), iso.domain, &[PLANT, CONTROLLER]);
    let e = env(&ks, true);
    let (ctx_a, sa) = create_node_context_with(&e, Some(iso.domain), Some(PLANT), "a").unwrap();
    let (ctx_b, sb) =
        create_node_context_with(&e, Some(iso.domain), Some(CONTROLLER), "b").unwrap();
    assert!(matches!(sa, Security::On { .. }) && matches!(sb, Security::On { .. }));
    let args = RosArgs::parse(["t"]).unwrap();
    let id_a = NodeIdentity::from_args(&args, "fjr_plant_node", "/").unwrap();
    let id_b = NodeIdentity::from_args(&args, "fjr_controller_node", "/").unwrap();
    let mut a = fjr_ros::mw::Node::Dds(
        ctx_a
            .new_node(
                id_a.node_name().unwrap(),
                NodeOptions::new().enable_rosout(false),
            )
            .unwrap(),
    );
    let mut b = fjr_ros::mw::Node::Dds(
        ctx_b
            .new_node(
                id_b.node_name().unwrap(),
                NodeOptions::new().enable_rosout(false),
            )
            .unwrap(),
    );
    let q = state_qos();
    let p = topics::publisher::<JointState>(&mut a, &id_a, "joint_states", &q).unwrap();
    let s = topics::subscription::<JointState>(&mut b, &id_b, "joint_states", &q).unwrap();
    let end = Instant::now() + Duration::from_secs(30);
    let mut got = None;
    while got.is_none() && Instant::now() < end {
        let _ = p.publish(sample_joint_state());
        std::thread::sleep(Duration::from_millis(50));
        if let Ok(Some((m, _))) = s.take() {
            got = Some(m);
        }
    }
    let got = got.expect("no sample between the secured participants within 30 s");
    assert_eq!(joint_state(&got), joint_state(&sample_joint_state()));
}

#[test]
fn enforce_refuses_bad_files_naming_them() {
    let Some(iso) = fjr_ros::isolated!() else {
        return;
    };
    let d = iso.domain;
    let root = sros2::scratch("refuse");
    let ks = sros2::keystore(&root.join("ks"), d, &[PLANT]);
    let other = sros2::keystore(&root.join("other"), d, &[PLANT]);
    let plant = sros2::enclave_dir(&ks, PLANT);
    let e = env(&ks, true);
    let good = std::fs::read(plant.join("cert.pem")).unwrap();
    let good_key = std::fs::read(plant.join("key.pem")).unwrap();

    // A missing enclave.
    let err = refusal(&e, d, "/fjr/nobody");
    let msg = err.to_string();
    assert!(matches!(err, SecurityError::NoEnclave { .. }), "{msg}");
    assert!(
        msg.contains("/fjr/nobody") && msg.contains("enclaves/fjr/nobody"),
        "{msg}"
    );

    // A certificate (and its key) from another CA.
    let o = sros2::enclave_dir(&other, PLANT);
    std::fs::copy(o.join("cert.pem"), plant.join("cert.pem")).unwrap();
    std::fs::copy(o.join("key.pem"), plant.join("key.pem")).unwrap();
    let msg = refusal(&e, d, PLANT).to_string();
    assert!(
        msg.contains(&format!("{}", plant.join("cert.pem").display()))
            && msg.contains("not signed by the identity CA"),
        "{msg}"
    );
    std::fs::write(plant.join("cert.pem"), &good).unwrap();
    std::fs::write(plant.join("key.pem"), &good_key).unwrap();

    // An expired certificate, signed by the right CA (sros2 has no option for the dates).
    expire(&ks, &plant.join("cert.pem"));
    let msg = refusal(&e, d, PLANT).to_string();
    assert!(
        msg.contains(&format!("{}", plant.join("cert.pem").display()))
            && msg.contains("expired on"),
        "{msg}"
    );
    std::fs::write(plant.join("cert.pem"), &good).unwrap();

    // A tampered permissions file: the plant granted itself fjr/torque_cmd as a publisher.
    let p7s = std::fs::read_to_string(plant.join("permissions.p7s")).unwrap();
    let tampered = p7s.replacen(
        "<topic>rt/dynamic_joint_states</topic>",
        "<topic>rt/dynamic_joint_states</topic><topic>rt/fjr/torque_cmd</topic>",
        1,
    );
    assert_ne!(
        tampered, p7s,
        "the permissions document lists rt/dynamic_joint_states"
    );
    std::fs::write(plant.join("permissions.p7s"), tampered).unwrap();
    let msg = refusal(&e, d, PLANT).to_string();
    assert!(
        msg.contains(&format!("{}", plant.join("permissions.p7s").display()))
            && msg.contains("signature does not verify"),
        "{msg}"
    );
    std::fs::write(plant.join("permissions.p7s"), p7s).unwrap();

    // A missing file.
    std::fs::remove_file(plant.join("governance.p7s")).unwrap();
    let msg = refusal(&e, d, PLANT).to_string();
    assert!(
        msg.contains(&format!("{}", plant.join("governance.p7s").display()))
            && msg.contains("no such file"),
        "{msg}"
    );
    // Permissive: the same missing file starts unsecured, with the warning.
    match create_node_context_with(&env(&ks, false), Some(d), Some(PLANT), "test") {
        Ok((_, Security::Unsecured { warning })) => {
            assert!(
                warning.contains("governance.p7s") && warning.contains("WITHOUT"),
                "{warning}"
            )
        }
        Ok((_, s)) => panic!("{s:?}"),
        Err(e) => panic!("{e}"),
    }
    std::fs::remove_dir_all(&root).unwrap();
}

/// Re-signs `cert` with the keystore's identity CA, valid only in the past.
fn expire(ks: &std::path::Path, cert: &std::path::Path) {
    use openssl::{asn1::Asn1Time, hash::MessageDigest, pkey::PKey, x509::X509};
    let old = X509::from_pem(&std::fs::read(cert).unwrap()).unwrap();
    let ca =
        X509::from_pem(&std::fs::read(ks.join("public/identity_ca.cert.pem")).unwrap()).unwrap();
    let ca_key =
        PKey::private_key_from_pem(&std::fs::read(ks.join("private/identity_ca.key.pem")).unwrap())
            .unwrap();
    let mut b = X509::builder().unwrap();
    b.set_version(2).unwrap();
    b.set_serial_number(old.serial_number()).unwrap();
    b.set_subject_name(old.subject_name()).unwrap();
    b.set_issuer_name(ca.subject_name()).unwrap();
    b.set_pubkey(&old.public_key().unwrap()).unwrap();
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs() as i64;
    b.set_not_before(&Asn1Time::from_unix(now - 20 * 86400).unwrap())
        .unwrap();
    b.set_not_after(&Asn1Time::from_unix(now - 10 * 86400).unwrap())
        .unwrap();
    b.sign(&ca_key, MessageDigest::sha256()).unwrap();
    std::fs::write(cert, b.build().to_pem().unwrap()).unwrap();
}
