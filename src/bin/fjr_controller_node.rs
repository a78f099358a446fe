//! `fjr_controller_node [--ros-args -p name:=value --params-file FILE -r __ns:=/ns …]`

use fjr_controller_node::node::{ControllerNode, DECL};
use std::process::ExitCode;

fn main() -> ExitCode {
    fjr_ros::cli::run_node_main(&DECL, |ctx, id, params, stop| async move {
        let node = ControllerNode::new(&ctx, id, params)?;
        let s = node.run(stop).await?;
        log::info!(
            "stopped after answering {} states ({} rejected messages; \
                 {} samples refused by DDS, {} writers replaced)",
            s.counters.answered,
            s.counters.rejected,
            s.publishers.failed,
            s.publishers.rebuilds
        );
        Ok(())
    })
}
