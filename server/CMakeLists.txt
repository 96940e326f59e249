# mocapnoised arrives with the service issue.
