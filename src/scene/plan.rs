//! A figure's plan: its tasks, each added once, and a typed handle per task through which the
//! figure reads the task's output. A handle of a sweep reads rows, of a threshold search a
//! threshold, of a kick loop a loop: reading an output by the wrong position or as the wrong
//! kind cannot compile.

use super::figure::Data;
use super::task::{HessianTask, KickTask, SweepTask, Task};
use crate::error::Error;
use crate::protocol::kick::KickLoop;
use crate::protocol::relax::State;
use crate::protocol::sweep::SweepRow;
use crate::protocol::threshold::HessianThreshold;
use std::marker::PhantomData;

/// The tasks of a figure, without repeats, in the order they were first added.
#[derive(Default)]
pub struct Plan {
    tasks: Vec<Task>,
}

/// The output of the task at `index` of a [`Plan`], read as `K`.
#[derive(Debug)]
pub struct Handle<K> {
    index: usize,
    kind: PhantomData<K>,
}

impl<K> Clone for Handle<K> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<K> Copy for Handle<K> {}

/// What a [`Handle`] reads.
#[derive(Debug)]
pub enum Sweep {}
#[derive(Debug)]
pub enum Threshold {}
#[derive(Debug)]
pub enum Kick {}

impl Plan {
    fn add<K>(&mut self, task: Task) -> Handle<K> {
        let index = match self.tasks.iter().position(|t| *t == task) {
            Some(i) => i,
            None => {
                self.tasks.push(task);
                self.tasks.len() - 1
            }
        };
        Handle {
            index,
            kind: PhantomData,
        }
    }

    pub fn sweep(&mut self, t: SweepTask) -> Handle<Sweep> {
        self.add(Task::Sweep(t))
    }

    pub fn threshold(&mut self, t: HessianTask) -> Handle<Threshold> {
        self.add(Task::Hessian(t))
    }

    pub fn kick(&mut self, t: KickTask) -> Handle<Kick> {
        self.add(Task::Kick(t))
    }

    pub fn tasks(&self) -> &[Task] {
        &self.tasks
    }

    pub fn into_tasks(self) -> Vec<Task> {
        self.tasks
    }
}

impl Data<'_> {
    fn output_of<K>(&self, h: Handle<K>) -> Result<&super::task::Output, Error> {
        self.outputs
            .get(h.index)
            .map(|o| o.as_ref())
            .ok_or_else(|| Error::Other(format!("no output for task {}", h.index)))
    }

    /// The rows and end state of a sweep (`Err` where the task failed).
    pub fn sweep(&self, h: Handle<Sweep>) -> Result<(&[SweepRow], &State), Error> {
        let o = self.output_of(h)?;
        Ok((o.rows()?, o.end()?))
    }

    pub fn threshold(&self, h: Handle<Threshold>) -> Result<&HessianThreshold, Error> {
        self.output_of(h)?.threshold()
    }

    pub fn kick(&self, h: Handle<Kick>) -> Result<&KickLoop, Error> {
        self.output_of(h)?.kick_loop()
    }
}
