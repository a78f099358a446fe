//! The `main` of an fjr node binary (ROS arguments, logging, parameters, context, runtime, Ctrl-C),
//! and [`run_until_signal`], the runtime-plus-signal set-up every fjr binary uses.
//!
//! Exit codes: 0 after a clean stop (Ctrl-C / SIGTERM), 2 for a bad command line, parameter,
//! `ROS_DOMAIN_ID` or SROS2 file (with a message naming it, never a panic), 1 for a runtime failure.

use crate::names::NodeIdentity;
use crate::realtime::{hold_cpu_latency, Realtime};
use crate::ros_args::RosArgs;
use crate::shell::NodeDecl;
use fjr_core::config::SharedSettings;
use fjr_core::params::ParamSet;
use std::future::Future;
use std::process::ExitCode;
use tokio::sync::watch;

/// Runs the node binary of `decl`: its parameters are resolved and checked first (any error exits
/// 2 before DDS starts); `run` builds the node on the context and runs it until the stop signal.
pub fn run_node_main<Fut>(
    decl: &NodeDecl,
    run: impl FnOnce(crate::mw::Context, NodeIdentity, ParamSet, watch::Receiver<bool>) -> Fut,
) -> ExitCode
where
    Fut: Future<Output = anyhow::Result<()>>,
{
    let default_name = decl.name;
    let usage = format!(
        "usage: {default_name} [--ros-args [-p NAME:=VALUE] [--params-file FILE] [-r FROM:=TO] [-r __node:=NAME] [-r __ns:=/NS] [--log-level LEVEL] [--enclave /ENCLAVE]]\n\
         Parameters: later --params-file override earlier ones; -p always overrides every file."
    );
    let args = match RosArgs::from_env() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("error: {default_name}: {e}\n{usage}");
            return ExitCode::from(2);
        }
    };
    if args
        .user_args
        .iter()
        .skip(1)
        .any(|a| a == "-h" || a == "--help")
    {
        println!("{usage}");
        return ExitCode::SUCCESS;
    }
    if let Some(extra) = args.user_args.get(1) {
        eprintln!("error: {default_name}: unexpected argument '{extra}' (node options go after --ros-args)\n{usage}");
        return ExitCode::from(2);
    }
    crate::logging::init(&args.log_levels);
    // One participant for the life of this process: a RustDDS thread that ends is a dead node.
    crate::sentinel::watch_dds_threads();
    let id = match NodeIdentity::from_args(&args, default_name, "/") {
        Ok(id) => id,
        Err(e) => {
            eprintln!("error: {default_name}: {e}");
            return ExitCode::from(2);
        }
    };
    let fqn = id.fully_qualified_name();
    let prepared = match decl.resolve(&args, &id) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: {fqn}: {e}");
            return ExitCode::from(2);
        }
    };
    // The DDS threads start inside the context: on the node's realtime scheduling, if it has one.
    let shared = SharedSettings::from_params(&prepared).ok();
    let realtime = shared
        .as_ref()
        .map(|s| Realtime::new(s.realtime_priority, s.realtime_cpu))
        .unwrap_or_default();
    // Held until the node ends.
    let _cpu_latency = shared.and_then(|s| hold_cpu_latency(s.realtime_cpu_dma_latency, &fqn));
    // SROS2: the enclave from --enclave or ROS_SECURITY_ENCLAVE_OVERRIDE; under Enforce a missing
    // or invalid file stops the node here, before anything is published.
    let (ctx, scheduled) = realtime
        .for_transport(|| crate::context::create_mw_context(None, args.enclave.as_deref(), &fqn));
    if let Err(e) = scheduled {
        log::warn!(
            "{fqn}: {}: middleware threads on normal scheduling ({e})",
            realtime.describe()
        );
    }
    let ctx = match ctx {
        Ok((c, security)) => {
            if let crate::security::Security::On { enclave, dir } = &security {
                log::info!("{fqn}: SROS2 enclave {enclave} ({})", dir.display());
            }
            if c.middleware() != crate::mw::Middleware::Dds {
                log::info!("{fqn}: on {} ({})", c.middleware(), crate::rmw::ZENOH_RMW);
            }
            c
        }
        Err(e) => {
            eprintln!("error: {fqn}: {e}");
            return ExitCode::from(2);
        }
    };
    let result = match run_until_signal(|stop| run(ctx, id, prepared, stop)) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {fqn}: cannot start the runtime: {e}");
            return ExitCode::from(1);
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {fqn}: {e:#}");
            ExitCode::from(1)
        }
    }
}

/// Runs `f` to completion on a fresh multi-thread tokio runtime (2 workers, every driver), handing it
/// a stop flag that turns true on the first Ctrl-C or SIGTERM. The only error is a runtime that
/// cannot be built; what `f` returns, error or not, is `T`.
///
/// This is the one place where fjr's binaries (the node executables, `fjr launch`, `fjr record`)
/// set up their runtime and their signal handling.
pub fn run_until_signal<F, Fut, T>(f: F) -> std::io::Result<T>
where
    F: FnOnce(watch::Receiver<bool>) -> Fut,
    Fut: Future<Output = T>,
{
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    Ok(rt.block_on(async move {
        let (tx, rx) = watch::channel(false);
        tokio::spawn(async move {
            wait_for_shutdown_signal().await;
            log::info!("shutting down");
            let _ = tx.send(true);
        });
        f(rx).await
    }))
}

/// Resolves on Ctrl-C or SIGTERM.
pub async fn wait_for_shutdown_signal() {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{signal, SignalKind};
        match signal(SignalKind::terminate()) {
            Ok(mut term) => {
                tokio::select! {
                    _ = tokio::signal::ctrl_c() => {}
                    _ = term.recv() => {}
                }
            }
            Err(_) => {
                let _ = tokio::signal::ctrl_c().await;
            }
        }
    }
    #[cfg(not(unix))]
    {
        let _ = tokio::signal::ctrl_c().await;
    }
}
