//! Recording a run: a [`Recorder`] plugged into the runtime's observer hook.

use std::path::Path;

use super::{ChannelSource, ChannelSpec, Group, Metadata, Options, Recorder, TraceError};
use crate::plan::Plan;
use crate::runtime::Simulation;
use crate::runtime::driver::Observer;
use crate::world::{World, WorldEvent};

/// Records every step of a simulation (channels of [`ChannelSpec::for_plan`]) and
/// the world's events. A recording error stops recording, is kept, and is returned
/// by [`finish`](RunRecorder::finish); the run itself goes on.
pub struct RunRecorder {
    rec: Option<Recorder>,
    /// The recorded channels, in the recorder's order (followed across swaps).
    specs: Vec<ChannelSpec>,
    /// Where each channel's value lives in the running plan (`None`: gone since
    /// a swap; recorded as NaN).
    sources: Vec<Option<ChannelSource>>,
    /// NaNs for channels that are gone.
    nan: Vec<f64>,
    /// Hash of the sources last written to the file.
    source_hash: u64,
    /// Values computed for the step (timing variables), one slot per channel.
    scratch: Vec<f64>,
    /// The world's truth values of the step.
    truth: Vec<f64>,
    error: Option<TraceError>,
}

impl RunRecorder {
    /// Create `path` for `plan` run against `world`: the plan's channels, then the
    /// world's ground truth as `world.NAME` channels; the world's name, `scenario`
    /// and `seed` go into the metadata.
    pub fn create(
        path: &Path,
        plan: &Plan,
        world: &dyn World,
        scenario: &str,
        seed: u64,
        options: Options,
    ) -> Result<Self, TraceError> {
        let (mut specs, mut sources): (Vec<_>, Vec<_>) =
            ChannelSpec::for_plan(plan).into_iter().unzip();
        for (j, name) in world.truth_names().iter().enumerate() {
            specs.push(ChannelSpec::scalar(
                format!("world.{name}"),
                "",
                Group::World,
            ));
            sources.push(ChannelSource::Truth(j));
        }
        let mut meta = Metadata::for_plan(plan);
        meta.world = world.name().to_string();
        meta.scenario = scenario.to_string();
        meta.seed = Some(seed);
        let rec = Recorder::create(path, &meta, specs.clone(), options)?;
        let nan = vec![f64::NAN; specs.iter().map(|s| s.kind.len()).max().unwrap_or(1)];
        Ok(Self {
            rec: Some(rec),
            scratch: vec![0.0; sources.len()],
            truth: vec![f64::NAN; world.truth_names().len()],
            specs,
            sources: sources.into_iter().map(Some).collect(),
            nan,
            source_hash: plan.source_hash(),
            error: None,
        })
    }

    /// The run continues on `plan` (`dfc run --watch`, `--live`): sources not
    /// yet in the file are written (`Recorder::sources`); each recorded
    /// channel follows the element of the same name and shape; channels of
    /// elements that are gone record NaN, and elements the trace did not have
    /// are not recorded (a trace's channels are fixed when it is created).
    pub fn swap(&mut self, plan: &Plan) {
        let hash = plan.source_hash();
        if hash != self.source_hash {
            self.source_hash = hash;
            let texts: Vec<(String, String)> = plan
                .sources
                .iter()
                .map(|s| (s.path.clone(), s.text.clone()))
                .collect();
            if let Some(rec) = self.rec.as_mut()
                && let Err(e) = rec.sources(hash, &texts)
            {
                self.error = Some(e);
                self.rec = None;
            }
        }
        let next = ChannelSpec::for_plan(plan);
        for (spec, src) in self.specs.iter().zip(&mut self.sources) {
            if matches!(src, Some(ChannelSource::Truth(_))) {
                continue;
            }
            *src = next
                .iter()
                .find(|(s, _)| s.name == spec.name && s.kind == spec.kind)
                .map(|(_, c)| *c);
        }
    }

    /// Record an event that is not the world's (`source`: who made it).
    pub fn event(&mut self, t: f64, source: &str, name: &str, detail: &str) {
        let Some(rec) = self.rec.as_mut() else { return };
        if let Err(e) = rec.event(t, source, name, detail) {
            self.error = Some(e);
            self.rec = None;
        }
    }

    /// Finish the file; the first recording error, if any, comes back here.
    pub fn finish(mut self) -> Result<u64, TraceError> {
        let rec = self.rec.take();
        match (self.error.take(), rec) {
            (Some(e), _) => Err(e),
            (None, Some(r)) => r.finish(),
            (None, None) => Ok(0),
        }
    }
}

impl Observer for RunRecorder {
    fn on_step(&mut self, sim: &Simulation, world: &dyn World) {
        let Some(rec) = self.rec.as_mut() else { return };
        if rec.due() {
            world.truth(&mut self.truth);
            for (slot, src) in self.scratch.iter_mut().zip(&self.sources) {
                if let Some(ChannelSource::Timing(i, v)) = *src {
                    *slot = sim.timing_var(i, v);
                }
            }
        }
        let (sources, scratch, truth) = (&self.sources, &self.scratch, &self.truth);
        let (specs, nan) = (&self.specs, &self.nan);
        let r = rec.record(sim.time(), |i| match sources[i] {
            None => &nan[..specs[i].kind.len()],
            Some(ChannelSource::Node(j)) => &sim.node_activations()[j.index()..j.index() + 1],
            Some(ChannelSource::Field { offset, len, .. }) => {
                &sim.field_activations()[offset..offset + len]
            }
            Some(ChannelSource::Readout(j)) => &sim.readouts()[j.index()..j.index() + 1],
            Some(ChannelSource::Sensor(j)) => &sim.sensors()[j.index()..j.index() + 1],
            Some(ChannelSource::Motor(j)) => &sim.motors()[j.index()..j.index() + 1],
            Some(ChannelSource::Timing(..)) => &scratch[i..i + 1],
            Some(ChannelSource::Truth(j)) => &truth[j..j + 1],
        });
        if let Err(e) = r {
            self.error = Some(e);
            self.rec = None;
        }
    }

    fn on_events(&mut self, events: &[WorldEvent]) {
        let Some(rec) = self.rec.as_mut() else { return };
        for e in events {
            if let Err(err) = rec.world_event(e) {
                self.error = Some(err);
                self.rec = None;
                return;
            }
        }
    }
}
