// Follows a job over WS /api/v1/jobs/{id}/stream: JSON events (hello, progress, patch, done,
// failed, canceled; proto/schemas/stream-event.schema.json) and binary Draco patch frames, each
// right after its `patch` event; a frame carries `patches`, the patches its event named (a
// batched frame holds several). Listeners:
//   stream.on( 'hello' | 'progress' | 'patch' | 'frame' | 'done' | 'failed' | 'canceled' | 'revision' | 'error' | 'close', fn )
//
// By default the stream is a *follow* stream (`?follow=true`, proto/stream-frames.md "Follow
// streams"): after `done` the server keeps it open and sends every trajectory update of the job as
// `patch` events and frames of the new revision (emitted as 'frame', like the first ones; keep the
// newest revision per patch), then a `revision` event ('revision'). Close it (close() / dispose())
// when the revisions are no longer wanted. `{ follow: false }` gives the plain stream that the
// server closes after the final event. A server without follow streams closes it after `done`
// (1000) as before; `followed` tells whether the server agreed (its `hello`).

import { StreamFrameParser } from './StreamFrameParser.js';

const PREFIX = 'JobStream: ';

export class JobStream {

	constructor( url, { WebSocketImpl = globalThis.WebSocket, follow = true } = {} ) {

		this.follow = follow;
		this.url = follow ? JobStream.followUrl( url ) : url;
		this.followed = false; // the server's hello said `follow: true`
		this.revision = null; // the newest revision announced by a `revision` event
		this.WebSocketImpl = WebSocketImpl;
		this.parser = new StreamFrameParser();
		this.socket = null;
		this.finished = false;
		this._listeners = new Map();
		this._expect = null; // the `patch` event whose frame comes next
		this._closing = false; // close() was called

	}

	/** The stream URL with `follow=true` in its query (other parameters, e.g. access_token, kept). */
	static followUrl( url ) {

		const hash = url.indexOf( '#' );
		const base = hash >= 0 ? url.slice( 0, hash ) : url;
		const q = base.indexOf( '?' );
		const params = q >= 0 ? base.slice( q + 1 ).split( '&' ).filter( ( kv ) => kv && kv.split( '=' )[ 0 ] !== 'follow' ) : [];
		params.push( 'follow=true' );
		return ( q >= 0 ? base.slice( 0, q ) : base ) + '?' + params.join( '&' ) + ( hash >= 0 ? url.slice( hash ) : '' );

	}

	on( type, fn ) {

		if ( ! this._listeners.has( type ) ) this._listeners.set( type, [] );
		this._listeners.get( type ).push( fn );
		return this;

	}

	open() {

		const ws = new this.WebSocketImpl( this.url );
		ws.binaryType = 'arraybuffer';
		ws.onmessage = ( event ) => this.handleMessage( event.data );
		ws.onerror = () => {

			if ( ! this.finished ) this._emit( 'error', new Error( PREFIX + 'WebSocket error on ' + this.url ) );

		};

		ws.onclose = ( event ) => {

			const why = ' (code ' + event.code + ( event.reason ? ', ' + event.reason : '' ) + ')';
			if ( ! this.finished && event.code !== 1000 ) this._emit( 'error', new Error( PREFIX + 'stream closed before the job ended' + why ) );
			// After `done` a follow stream only ends on purpose; 1008 means the server dropped
			// revisions for a reader that fell behind (reopen the stream to get the newest one).
			else if ( this.finished && this.followed && ! this._closing && event.code === 1008 ) this._emit( 'error', new Error( PREFIX + 'follow stream closed by the server, later revisions are not received' + why ) );
			this._emit( 'close', event );

		};

		this.socket = ws;
		return this;

	}

	/** Feeds one message (string or ArrayBuffer); public so tests can drive it without sockets. */
	handleMessage( data ) {

		if ( typeof data === 'string' ) {

			let event;
			try {

				event = JSON.parse( data );

			} catch ( e ) {

				this._emit( 'error', new Error( PREFIX + 'event is not JSON: ' + data.slice( 0, 80 ) ) );
				return;

			}

			switch ( event.type ) {

				case 'patch':
					this._expect = event;
					this._emit( 'patch', event );
					break;
				case 'done':
				case 'failed':
				case 'canceled':
					this.finished = true;
					this._emit( event.type, event );
					break;
				case 'revision':
					// a trajectory update is complete: its frames came right before
					this.revision = event.revision;
					this._emit( 'revision', event );
					break;
				case 'hello':
					this.followed = event.follow === true;
					this._emit( event.type, event );
					break;
				case 'progress':
					this._emit( event.type, event );
					break;
				default:
					// unknown event types are skipped (forward compatible)
					break;

			}

			return;

		}

		let frame;
		try {

			frame = this.parser.parse( data );

		} catch ( e ) {

			this._emit( 'error', e );
			return;

		}

		const announced = this._expect;
		this._expect = null;
		if ( announced && ( announced.patch !== frame.patch || announced.revision !== frame.revision ) ) {

			this._emit( 'error', new Error( PREFIX + 'frame of patch ' + frame.patch + ' rev ' + frame.revision + ' does not match the announced patch ' + announced.patch + ' rev ' + announced.revision ) );

		}

		// A batched frame holds several patches; its `patch` event names them (the envelope only
		// has the first). Without an announcement the frame stands for its first patch.
		frame.patches = announced && Array.isArray( announced.patches ) && announced.patches.length ? announced.patches.slice() : [ frame.patch ];
		this._emit( 'frame', frame );

	}

	close() {

		this.finished = true;
		this._closing = true;
		if ( this.socket ) this.socket.close( 1000 );
		return this;

	}

	dispose() {

		this.close();
		this._listeners.clear();
		this.socket = null;

	}

	_emit( type, value ) {

		const list = this._listeners.get( type );
		if ( ! list ) return;
		for ( const fn of list ) fn( value );

	}

}
