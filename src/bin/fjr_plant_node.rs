//! `fjr_plant_node [--ros-args -p name:=value --params-file FILE -r __ns:=/ns …]`

use fjr_plant_node::node::{PlantNode, DECL};
use std::process::ExitCode;

fn main() -> ExitCode {
    fjr_ros::cli::run_node_main(&DECL, |ctx, id, params, stop| async move {
        let node = PlantNode::new(&ctx, id, params)?;
        let s = node.run(stop, None).await?;
        log::info!(
            "stopped at t = {:.3} s after {} steps ({} commands, {} rejected; \
             {} samples refused by DDS, {} writers replaced); state -> command: {}; \
             {:.2} ‰ of periods missed their answer",
            s.t,
            s.counters.steps,
            s.counters.commands,
            s.counters.rejected_commands,
            s.publishers.failed,
            s.publishers.rebuilds,
            s.latency.quantiles(),
            s.latency.missed_per_mille()
        );
        Ok(())
    })
}
