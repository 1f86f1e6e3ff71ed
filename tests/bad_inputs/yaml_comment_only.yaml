# a study file with nothing but a comment

