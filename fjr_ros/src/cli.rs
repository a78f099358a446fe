//! The `main` of an fjr node binary: ROS arguments, logging, parameters, context, runtime, Ctrl-C.
//!
//! Exit codes: 0 after a clean stop (Ctrl-C / SIGTERM), 2 for a bad command line, parameter or
//! `ROS_DOMAIN_ID` (with a message naming it, never a panic), 1 for a runtime failure.

use crate::names::NodeIdentity;
use crate::ros_args::RosArgs;
use fjr_core::params::ParamError;
use std::future::Future;
use std::process::ExitCode;
use tokio::sync::watch;

/// Runs a node binary. `prepare` resolves and checks the node's parameters (any error exits 2
/// before DDS starts); `run` builds the node on the context and runs it until the stop signal.
pub fn run_node_main<P, Fut>(
    default_name: &str,
    prepare: impl FnOnce(&RosArgs, &NodeIdentity) -> Result<P, ParamError>,
    run: impl FnOnce(ros2_client::Context, NodeIdentity, P, watch::Receiver<bool>) -> Fut,
) -> ExitCode
where
    Fut: Future<Output = anyhow::Result<()>>,
{
    let usage = format!(
        "usage: {default_name} [--ros-args [-p NAME:=VALUE] [--params-file FILE] [-r FROM:=TO] [-r __node:=NAME] [-r __ns:=/NS] [--log-level LEVEL]]\n\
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
    let id = match NodeIdentity::from_args(&args, default_name, "/") {
        Ok(id) => id,
        Err(e) => {
            eprintln!("error: {default_name}: {e}");
            return ExitCode::from(2);
        }
    };
    let fqn = id.fully_qualified_name();
    let prepared = match prepare(&args, &id) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: {fqn}: {e}");
            return ExitCode::from(2);
        }
    };
    let ctx = match crate::context::create_context() {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {fqn}: {e}");
            return ExitCode::from(2);
        }
    };
    let rt = match tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
    {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("error: {fqn}: cannot start the runtime: {e}");
            return ExitCode::from(1);
        }
    };
    let result = rt.block_on(async move {
        let (tx, rx) = watch::channel(false);
        tokio::spawn(async move {
            wait_for_shutdown_signal().await;
            log::info!("shutting down");
            let _ = tx.send(true);
        });
        run(ctx, id, prepared, rx).await
    });
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {fqn}: {e:#}");
            ExitCode::from(1)
        }
    }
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
