// Timeline state of the morph: time t in [0, 1], play/pause, speed, and what happens at the end
// (once, loop, ping-pong). tick( seconds ) advances it; listeners get the new t.

import { playbackTime } from './bezier.js';

export class Playback {

	constructor() {

		this.duration = 3; // seconds for t: 0 -> 1 at speed 1
		this.speed = 1;
		this.repeat = 'pingpong';
		this.playing = false;
		this.phase = 0; // unbounded; t = playbackTime( phase, repeat )
		this._listeners = [];

	}

	get time() {

		return playbackTime( this.phase, this.repeat );

	}

	onChange( fn ) {

		this._listeners.push( fn );
		return this;

	}

	setSpeed( s ) {

		this.speed = s;
		return this;

	}

	setRepeat( r ) {

		if ( ! [ 'once', 'loop', 'pingpong' ].includes( r ) ) throw new Error( 'Playback: unknown repeat mode "' + r + '"' );
		const t = this.time;
		this.repeat = r;
		this.phase = t;
		return this;

	}

	/** Jumps to time t (scrubbing); keeps playing if it was. */
	seek( t ) {

		this.phase = Math.min( 1, Math.max( 0, t ) );
		this._emit();
		return this;

	}

	play() {

		if ( this.repeat === 'once' && this.phase >= 1 ) this.phase = 0;
		this.playing = true;
		return this;

	}

	pause() {

		this.playing = false;
		return this;

	}

	toggle() {

		return this.playing ? this.pause() : this.play();

	}

	tick( seconds ) {

		if ( ! this.playing ) return false;
		this.phase += ( seconds * this.speed ) / this.duration;
		if ( this.repeat === 'once' && this.phase >= 1 ) {

			this.phase = 1;
			this.playing = false;

		}

		this._emit();
		return true;

	}

	_emit() {

		const t = this.time;
		for ( const fn of this._listeners ) fn( t );

	}

}
