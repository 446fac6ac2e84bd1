# The bridge from rl/ to driving: the driving env and observations, policy checkpoints, the
# learned controllers, the teacher prior and the training recipes.
offroad_area(learning DEPENDS core terrain scenario sim episode control planning nn rl)
