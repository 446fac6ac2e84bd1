# The episode core: one vehicle's episode on a World - stepped with actions inside the controllers'
# action contract and observed through the one observation stage - shared by the evaluation
# episodes (harness/), the training envs (learning/) and the videos.
offroad_area(episode DEPENDS core sim render)
