//! Perception node: `camera/image` → `perception/people`.
//!
//! The logic is [`hri_perception::Perception`] (pose, faces, emotion, features, tracks);
//! [`PerceptionTask`] turns one decoded frame into the message. The adapter runs the two stages
//! on two threads, so that when frames queue up (a pipelined lockstep, real time) the pose
//! network already works on frame k + 1 while the person stage finishes frame k; each frame's
//! message is the same as from one thread, because the person stage sees the frames in order.

use std::thread::JoinHandle;

use hri_perception::{
    Frame, FramePoses, Perception, PerceptionConfig, PersonObservation, PersonStage, StageTimings,
};

use super::{Link, NodeContext, Participant, serve, serve_failed, spawn_named};
use crate::error::{Error, Result};
use crate::running::timeline::Point;
use crate::wire::topics::{
    self, CAMERA_IMAGE, FrameHeader, NODE_READY, NODE_STATUS, PERCEPTION_PEOPLE, PeopleMessage,
    RUN_CONTROL, WIRE_VERSION,
};

/// The perception node's topics.
pub(super) const PARTICIPANT: Participant = Participant {
    name: "perception",
    subscribes: &[CAMERA_IMAGE, RUN_CONTROL],
    publishes: &[PERCEPTION_PEOPLE, NODE_READY, NODE_STATUS],
};

/// The perception node's logic on one thread: a frame in, its `perception/people` out.
pub struct PerceptionTask {
    perception: Perception,
}

impl PerceptionTask {
    /// Loads the networks.
    pub fn new(config: &PerceptionConfig) -> Result<Self> {
        Ok(Self {
            perception: Perception::new(config)?,
        })
    }

    /// Forgets the tracks (a new case).
    pub fn reset(&mut self) {
        self.perception.reset();
    }

    /// The people of one frame.
    pub fn step(&mut self, header: &FrameHeader, frame: &Frame) -> Result<PeopleMessage> {
        let people = self.perception.process(frame)?;
        Ok(people_message(header, people, self.perception.timings()))
    }
}

/// The message of one frame's people.
fn people_message(
    header: &FrameHeader,
    people: Vec<PersonObservation>,
    timings: StageTimings,
) -> PeopleMessage {
    PeopleMessage {
        version: WIRE_VERSION,
        frame: header.frame,
        time_ns: header.time_ns,
        people,
        timings,
    }
}

/// What the pose thread hands the person thread, in frame order.
enum PersonWork {
    /// A new case: forget the tracks.
    Reset,
    /// A frame and its poses.
    Frame {
        header: FrameHeader,
        frame: Frame,
        poses: FramePoses,
    },
}

/// Starts the perception node (threads `perception-pose` and `perception-people`).
pub fn spawn_perception(
    context: NodeContext,
    config: PerceptionConfig,
) -> Result<JoinHandle<Result<()>>> {
    let link = Link::new(context, PARTICIPANT);
    spawn_named("perception-pose", move || {
        let (pose_stage, person_stage) = match Perception::new(&config) {
            Ok(p) => p.into_stages(),
            Err(e) => return serve_failed(&link, Error::from(e)),
        };
        // Both the reset and the frame handler reach the pose stage (it may follow people).
        let pose_stage = std::cell::RefCell::new(pose_stage);
        // Two frames queued at most: the pose thread never runs far ahead of the sim.
        let (work, queue) = std::sync::mpsc::sync_channel::<PersonWork>(2);
        let person_thread = spawn_person_stage(link.clone(), person_stage, queue)?;
        let served = serve(
            &link,
            CAMERA_IMAGE,
            || {
                pose_stage.borrow_mut().reset();
                // A closed queue means the person thread failed; the next frame reports it.
                let _ = work.send(PersonWork::Reset);
            },
            |bytes| {
                let (header, rgb) = topics::decode_frame(bytes)?;
                link.mark(Point::PoseStart, header.frame);
                let frame = Frame::from_rgb(header.width, header.height, rgb.to_vec())?;
                let poses = pose_stage.borrow_mut().estimate(&frame)?;
                link.mark(Point::PoseDone, header.frame);
                work.send(PersonWork::Frame {
                    header,
                    frame,
                    poses,
                })
                .map_err(|_| Error::node("perception", "the person stage (faces, emotion) stopped"))
            },
        );
        drop(work);
        let person_result = super::join("perception", person_thread);
        // The person stage's own error says more than the pose thread's "it stopped".
        person_result.and(served)
    })
}

/// The perception node's second thread: faces, emotion, features, tracks; publishes.
fn spawn_person_stage(
    link: Link,
    mut stage: PersonStage,
    queue: std::sync::mpsc::Receiver<PersonWork>,
) -> Result<JoinHandle<Result<()>>> {
    spawn_named("perception-people", move || {
        for work in queue {
            let (header, frame, poses) = match work {
                PersonWork::Reset => {
                    stage.reset();
                    continue;
                }
                PersonWork::Frame {
                    header,
                    frame,
                    poses,
                } => (header, frame, poses),
            };
            link.mark(Point::PeopleStart, header.frame);
            let published =
                stage
                    .process(&frame, poses)
                    .map_err(Error::from)
                    .and_then(|(people, timings)| {
                        link.put_json(PERCEPTION_PEOPLE, &people_message(&header, people, timings))
                    });
            link.mark(Point::PeoplePublished, header.frame);
            if let Err(error) = published {
                link.report(&error);
                return Err(error);
            }
        }
        Ok(())
    })
}
