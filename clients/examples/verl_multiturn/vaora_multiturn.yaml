# python -m verl.trainer.main_ppo --config-path "$PWD/clients/examples/verl_multiturn" \
#   --config-name vaora_multiturn actor_rollout_ref.model.path=<your VLM> ...
# Run it from the checkout's root: the relative paths below resolve against the working directory.
hydra:
  searchpath:
    - pkg://verl.trainer.config   # verl's own ppo_trainer.yaml and its parts

defaults:
  - ppo_trainer
  - _self_

data:
  train_files: data/verl/cross1-train.parquet   # from `vaora-client dataset --env phyre --split cross1 --out data`
  val_files: data/verl/cross1-test.parquet
  image_key: images
  return_raw_chat: true
  max_prompt_length: 2048
  max_response_length: 4096                     # room for K answers and K - 1 feedback messages

actor_rollout_ref:
  rollout:
    name: vllm                                  # or sglang
    n: 4                                        # episodes per task: GRPO compares them
    multi_turn:
      enable: true
      max_assistant_turns: 2                    # at least max_attempts, or verl ends episodes sooner
    agent:
      default_agent_loop: vaora_feedback        # rows without an agent_name column use it
      agent_loop_config_path: clients/examples/verl_multiturn/agent_loop.yaml

algorithm:
  adv_estimator: grpo                           # on the episode score
# GDPO on the episode's two components needs verl 0.9.1's legacy trainer (its V1 trainer's advantage step
# reads only rm_scores): trainer.use_v1=false algorithm.adv_estimator=gdpo
# +algorithm.gdpo_reward_keys=[gated,grounding] (both are in reward_extra_info)
