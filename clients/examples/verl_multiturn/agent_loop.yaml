# verl agent loops (actor_rollout_ref.rollout.agent.agent_loop_config_path): verl instantiates the
# `_target_` once per trajectory and passes the other keys to its constructor.
- name: vaora_feedback
  _target_: vaora_client.verl_multiturn.VaoraFeedbackAgentLoop
  url: http://127.0.0.1:8000   # or leave out and set $VAORA_URL
  max_attempts: 2              # K: attempts per episode (1..16); 1 is the single-turn reward exactly
  expert: dqn                  # dqn | mc | sim | none
  expert_split: cross1         # the shipped expert of the split you train on (default full)
  reward: vaora                # vaora | vaora-rg-rp | vaora-rg-rc | vaora-rg | eg | binary | vaora-strict
  discount: 0.8                # the episode reward's factor per extra attempt
  on_error: raise              # raise (an outage stops training) | zero
  timeout_s: 120
