//! From frame records to verdicts a person reads: scoring a case, a suite's report,
//! comparing two reports, intervals, the HTML pages, charts and contact sheets, and writing
//! every file of a report folder.

pub mod compare;
pub mod contact_sheet;
pub mod html;
pub mod output;
pub mod plot;
pub mod report;
pub mod score;
pub mod stats;
