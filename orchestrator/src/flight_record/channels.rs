//! The flight's Foxglove channels, one set per run: every sink of the
//! run's context (flight.mcap, the live WebSocket server) gets the same
//! topics, schemas and messages.
//!
//! | topic | schema | what |
//! |---|---|---|
//! | `/scene/static` | `foxglove.SceneUpdate` | obstacles (cubes) and goals, once at t = 0 (and to each viewer that subscribes later) |
//! | `/scene/vehicles` | `foxglove.SceneUpdate` | every step: a sphere of the collision radius per vehicle coloured by role (leader red, follower blue, down grey), its label, its velocity setpoint as an arrow |
//! | `/tf` | `foxglove.FrameTransforms` | every step: `world` → `vehicle_<i>` (position and yaw; the scan plane stays level) |
//! | `/vehicle/<i>/lidar/front`, `/vehicle/<i>/lidar/rear` | `foxglove.LaserScan` | every scan of a LiDAR vehicle, one channel per scanner; a range of 0 means no return |
//! | `/agent/<i>/beacon` | `swarmpass.Beacon` (JSON schema) | every beacon agent i sent |
//! | `/agent/<i>/command` | `swarmpass.Command` (JSON schema) | the velocity setpoint the world applied to vehicle i at each step (from telemetry) |
//! | `/events` | `foxglove.Log` | the recorder's events (as in `summary.json`) and the outcome |
//!
//! Foxglove's messages are protobuf (schema: the FileDescriptorSet);
//! swarmpass's own are JSON.

use std::collections::BTreeMap;
use std::sync::Arc;

use foxglove::messages::{FrameTransforms, LaserScan, Log, SceneUpdate};
use foxglove::{Channel, Context};
use model::scenario::Scenario;

use super::json::{BeaconMessage, CommandMessage};

/// Topic of the static scene (a late viewer is sent it on subscribing).
pub(crate) const SCENE_STATIC: &str = "/scene/static";
/// Topic of the vehicles' scene.
pub(crate) const SCENE_VEHICLES: &str = "/scene/vehicles";
/// Topic of the run's log lines.
pub(crate) const EVENTS: &str = "/events";

/// Every channel of a flight.
pub(crate) struct Channels {
    /// Shared with the live server's listener, which re-sends the scene.
    pub scene_static: Arc<Channel<SceneUpdate>>,
    pub scene_vehicles: Channel<SceneUpdate>,
    pub tf: Channel<FrameTransforms>,
    pub events: Channel<Log>,
    pub beacons: Vec<Channel<BeaconMessage>>,
    pub commands: Vec<Channel<CommandMessage>>,
    /// Front and rear scanner of each LiDAR vehicle.
    pub scans: Vec<Option<[Channel<LaserScan>; 2]>>,
}

impl Channels {
    /// One channel per topic and vehicle of `s`, in `ctx`.
    pub(crate) fn new(ctx: &Arc<Context>, s: &Scenario) -> Self {
        let n = s.vehicles.len() as u32;
        let lidar_meta = BTreeMap::from([
            ("max_range_m".to_string(), s.lidar.max_range.to_string()),
            ("beams".to_string(), s.lidar.beams.to_string()),
            ("no_return".to_string(), "0".to_string()),
        ]);
        let scanner = |i: u32, side: &str| {
            ctx.channel_builder(format!("/vehicle/{i}/lidar/{side}"))
                .metadata(lidar_meta.clone())
                .build()
        };
        Self {
            scene_static: Arc::new(ctx.channel_builder(SCENE_STATIC).build()),
            scene_vehicles: ctx.channel_builder(SCENE_VEHICLES).build(),
            tf: ctx.channel_builder("/tf").build(),
            events: ctx.channel_builder(EVENTS).build(),
            beacons: (0..n)
                .map(|i| ctx.channel_builder(format!("/agent/{i}/beacon")).build())
                .collect(),
            commands: (0..n)
                .map(|i| ctx.channel_builder(format!("/agent/{i}/command")).build())
                .collect(),
            scans: (0..n)
                .map(|i| {
                    s.has_lidar(i)
                        .then(|| [scanner(i, "front"), scanner(i, "rear")])
                })
                .collect(),
        }
    }
}
