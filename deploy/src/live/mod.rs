//! A live run, watched and steered: `status` (the world's and every agent's
//! state), `fault` (the running world's fault list) and `view` (the page in
//! the browser, the replay of a run directory and the Foxglove bridge).

pub mod fault;
pub mod status;
pub mod view;
